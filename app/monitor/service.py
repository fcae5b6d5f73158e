"""A participant as researchers see them, and the session controls (each audited)."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timedelta

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.diffs import unified_lines
from app.core.errors import Conflict
from app.core.timestamps import iso_utc
from app.editor import service as editor
from app.models import (
    CodeSnapshot,
    LikertAnswer,
    Page,
    Participant,
    Run,
    RunBatch,
    RunKind,
    RunStatus,
    SessionStatus,
    Study,
    StudySession,
    StudyVersion,
    Submission,
    TlxResponse,
    WorkerHeartbeat,
)
from app.participation.service import submit_session
from app.studies.service import study_of

ACTIONS = ("pause", "resume", "extend", "submit")


@dataclass
class SessionView:
    """One session with what a researcher needs to see of it."""

    session: StudySession
    remaining_seconds: float | None
    runs: list[Run]
    snapshots: int
    tlx: TlxResponse | None
    likert: list[LikertAnswer]

    @property
    def editing(self) -> bool:
        """Whether the participant is in this session's editor (its clock can be changed)."""
        return self.session.status == SessionStatus.EDITING


@dataclass
class ParticipantView:
    """A participant of a study, their version's number and their sessions."""

    participant: Participant
    version: StudyVersion
    sessions: list[SessionView]


def participant_view(db: Session, participant: Participant, now: datetime | None = None) -> ParticipantView:
    """Everything of the participant's sessions a researcher looks at."""
    now = now or utcnow()
    mine = select(StudySession).where(StudySession.participant_id == participant.id)
    sessions = db.scalars(mine.order_by(StudySession.number)).all()
    return ParticipantView(
        participant,
        db.get_one(StudyVersion, participant.study_version_id),
        [session_view(db, session, now) for session in sessions],
    )


def time_left(session: StudySession, now: datetime) -> float | None:
    """Seconds left on the clock of a session open in the editor; None for any other."""
    return editor.remaining_seconds(session, now) if session.status == SessionStatus.EDITING else None


def session_view(db: Session, session: StudySession, now: datetime) -> SessionView:
    """One session's clock, runs, editing history's length and questionnaire answers."""
    snapshots = db.scalar(select(func.count()).where(CodeSnapshot.session_id == session.id)) or 0
    answers = select(LikertAnswer).where(LikertAnswer.session_id == session.id)
    return SessionView(
        session,
        time_left(session, now),
        editor.session_runs(db, session.id),
        int(snapshots),
        db.scalar(select(TlxResponse).where(TlxResponse.session_id == session.id)),
        list(db.scalars(answers.order_by(LikertAnswer.position)).all()),
    )


def change_session(
    db: Session,
    participant: Participant,
    session: StudySession,
    action: str,
    actor: str,
    reason: str,
    minutes: float = 0.0,
) -> None:
    """Pause, resume, extend or submit the session now, with the reason in the audit log.

    Raises ValueError for a missing reason or a bad number of minutes, Conflict when the
    session's state does not allow the action.
    """
    if action == "pause":
        editor.pause(db, session, actor, reason)
    elif action == "resume":
        editor.resume(db, session, actor, reason)
    elif action == "extend":
        editor.extend(db, session, actor, minutes, reason)
    elif action == "submit":
        editor.require_reason(reason)
        study = study_of(db.get_one(StudyVersion, participant.study_version_id))
        if not submit_session(db, participant, study, session, automatic=True, by=(actor, reason.strip())):
            raise Conflict("This session is not open in the editor: there is nothing to submit.")
    else:
        raise ValueError(f"unknown action {action!r}; one of {', '.join(ACTIONS)}")


# --- the live monitor: one row per participant, derived from what happened -----------------

STATUSES = (
    "not started",
    "consented",
    "editing",
    "answering",
    "waiting",
    "completed",
    "withdrawn",
    "excluded",
)
"""What the monitor says of a participant (with the session's number where one applies)."""
SPARK_POINTS = 40
"""The latest run's curve is drawn from at most this many of its points."""


@dataclass
class MonitorRow:
    """One participant's line on the live monitor."""

    participant: Participant
    status: str
    session: StudySession | None
    remaining_seconds: float | None
    runs: int
    latest_run: Run | None
    curve: list[float]

    def as_dict(self) -> dict[str, object]:
        """The row for the monitor page's script."""
        session, run = self.session, self.latest_run
        return {
            "id": self.participant.id,
            "pseudonym": self.participant.pseudonym,
            "group": self.participant.group_key,
            "status": self.status,
            "session": session.number if session else None,
            "condition": session.condition if session else None,
            "page": self.participant.page,
            "remaining_seconds": None if self.remaining_seconds is None else round(self.remaining_seconds),
            "paused": bool(session and session.paused_at),
            "runs": self.runs,
            "latest_run": None if run is None else {"id": run.id, "status": run.status},
            "last_error": None if run is None else run.error_kind,
            "curve": self.curve,
            "last_seen": iso_utc(self.participant.last_seen_at),
        }


def status_of(participant: Participant, session: StudySession | None) -> str:
    """The participant's state in words the researcher filters by."""
    page = participant.page
    if participant.withdrawn_at is not None or page == Page.WITHDRAWN:
        return "withdrawn"
    if participant.excluded_at is not None:
        return "excluded"
    if page in (Page.DONE, Page.DEBRIEF):
        return "completed"
    if page == Page.CONSENT:
        return "not started"
    if page == Page.DEMOGRAPHICS or (page == Page.TUTORIAL and participant.session_number == 1):
        return "consented"
    if page == Page.EDITOR and session is not None and session.status == SessionStatus.EDITING:
        return "editing"
    if page in (Page.TLX, Page.LIKERT):
        return "answering"
    return "waiting"


def monitor_page(
    db: Session, slug: str, status: str, page: int, per_page: int, now: datetime | None = None
) -> tuple[list[MonitorRow], int]:
    """One page of the study's participants as the monitor shows them (oldest first), filtered
    by status, and how many the filter keeps in all; a few queries whatever the page's size."""
    now = now or utcnow()
    everyone = db.scalars(
        select(Participant).join(StudyVersion).join(Study).where(Study.slug == slug).order_by(Participant.id)
    ).all()
    current = current_sessions(db, [p.id for p in everyone])
    kept = [p for p in everyone if not status or status_of(p, current.get(p.id)) == status]
    shown = kept[(page - 1) * per_page : page * per_page]
    counts, latest = run_counts(db, [p.id for p in shown])
    curves = latest_curves(db, [run.id for run in latest.values()])
    rows = []
    for participant in shown:
        session = current.get(participant.id)
        run = latest.get(participant.id)
        rows.append(
            MonitorRow(
                participant,
                status_of(participant, session),
                session,
                time_left(session, now) if session else None,
                counts.get(participant.id, 0),
                run,
                curves.get(run.id, []) if run else [],
            )
        )
    return rows, len(kept)


def current_sessions(db: Session, participant_ids: list[int]) -> dict[int, StudySession]:
    """Each participant's current session (the one their session_number names)."""
    if not participant_ids:
        return {}
    rows = db.execute(
        select(StudySession)
        .join(Participant, Participant.id == StudySession.participant_id)
        .where(StudySession.participant_id.in_(participant_ids))
        .where(StudySession.number == Participant.session_number)
    ).scalars()
    return {session.participant_id: session for session in rows}


def run_counts(db: Session, participant_ids: list[int]) -> tuple[dict[int, int], dict[int, Run]]:
    """Each participant's number of test runs, and their latest run."""
    if not participant_ids:
        return {}, {}
    mine = (
        select(StudySession.participant_id, func.count(Run.id), func.max(Run.id))
        .join(Run, Run.session_id == StudySession.id)
        .where(StudySession.participant_id.in_(participant_ids), Run.kind == RunKind.TEST)
        .group_by(StudySession.participant_id)
    )
    counts, latest_ids = {}, {}
    for participant_id, count, latest_id in db.execute(mine).all():
        counts[participant_id] = int(count)
        latest_ids[latest_id] = participant_id
    runs = db.scalars(select(Run).where(Run.id.in_(list(latest_ids)))).all() if latest_ids else []
    return counts, {latest_ids[run.id]: run for run in runs}


def latest_curves(db: Session, run_ids: list[int]) -> dict[int, list[float]]:
    """The first repetition's points of each run, thinned to at most SPARK_POINTS."""
    if not run_ids:
        return {}
    points: dict[int, list[float]] = {}
    rows = db.execute(
        select(RunBatch.run_id, RunBatch.score)
        .where(RunBatch.run_id.in_(run_ids), RunBatch.repetition == 0)
        .order_by(RunBatch.run_id, RunBatch.index)
    ).all()
    for run_id, score in rows:
        points.setdefault(run_id, []).append(float(score))
    return {run_id: thinned(scores) for run_id, scores in points.items()}


def thinned(scores: list[float]) -> list[float]:
    """At most SPARK_POINTS of the scores, evenly spread, the first and the last kept."""
    n = len(scores)
    if n > SPARK_POINTS:
        scores = [scores[round(i * (n - 1) / (SPARK_POINTS - 1))] for i in range(SPARK_POINTS)]
    return [round(score, 4) for score in scores]


def queue_status(db: Session, silent_after: float, now: datetime | None = None) -> dict[str, object]:
    """The worker side: runs waiting and running, workers alive, runs that look stuck, failures
    in the last hour."""
    now = now or utcnow()
    by_status = dict(
        db.execute(
            select(Run.status, func.count(Run.id))
            .where(Run.status.in_([RunStatus.QUEUED, RunStatus.RUNNING]))
            .group_by(Run.status)
        ).all()
    )
    stale = now - timedelta(seconds=max(60.0, 3 * silent_after))
    stuck = db.scalar(
        select(func.count(Run.id)).where(Run.status == RunStatus.RUNNING, Run.heartbeat_at < stale)
    )
    failed = db.scalar(
        select(func.count(Run.id)).where(
            Run.status == RunStatus.FAILED, Run.finished_at >= now - timedelta(hours=1)
        )
    )
    alive = db.scalar(
        select(func.count()).where(WorkerHeartbeat.seen_at >= now - timedelta(seconds=silent_after))
    )
    return {
        "queued": int(by_status.get(RunStatus.QUEUED, 0)),
        "running": int(by_status.get(RunStatus.RUNNING, 0)),
        "workers": int(alive or 0),
        "stuck": int(stuck or 0),
        "failed_last_hour": int(failed or 0),
    }


def run_of(db: Session, participant: Participant, run_id: int) -> Run | None:
    """One of the participant's test runs."""
    return db.scalar(
        select(Run)
        .join(StudySession, StudySession.id == Run.session_id)
        .where(Run.id == run_id, StudySession.participant_id == participant.id)
    )


# --- a session's editing history --------------------------------------------------------------


@dataclass
class History:
    """A session's saved versions of the code, two of them compared, and its submission."""

    snapshots: list[CodeSnapshot]
    old: CodeSnapshot | None
    new: CodeSnapshot | None
    lines: list[tuple[str, str]]
    submission: Submission | None


def history(db: Session, session: StudySession, old_id: int | None, new_id: int | None) -> History:
    """The session's snapshots in order, and the diff from ``old_id`` to ``new_id`` (by default
    from the first to the last). ValueError if either is not one of this session's."""
    saved = select(CodeSnapshot).where(CodeSnapshot.session_id == session.id)
    snapshots = list(db.scalars(saved.order_by(CodeSnapshot.id)))
    submission = db.scalar(select(Submission).where(Submission.session_id == session.id))
    if not snapshots:
        return History([], None, None, [], submission)
    by_id = {snapshot.id: snapshot for snapshot in snapshots}
    old = by_id.get(old_id) if old_id is not None else snapshots[0]
    new = by_id.get(new_id) if new_id is not None else snapshots[-1]
    if old is None or new is None:
        raise ValueError("That version of the code is not one of this session's.")
    lines = unified_lines(old.source, new.source, f"#{old.seq} {old.reason}", f"#{new.seq} {new.reason}")
    return History(snapshots, old, new, lines, submission)

"""The live monitor: one row per participant, derived from what happened, and the worker side."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timedelta

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.timestamps import iso_utc
from app.editor import service as editor
from app.models import (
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
    WorkerHeartbeat,
)


def time_left(session: StudySession, now: datetime) -> float | None:
    """Seconds left on the clock of a session open in the editor; None for any other."""
    return editor.remaining_seconds(session, now) if session.status == SessionStatus.EDITING else None


STATUSES = (
    "not started",
    "consented",
    "editing",
    "answering",
    "timed out",
    "waiting",
    "completed",
    "withdrawn",
    "excluded",
    "deleted",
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
    if participant.deleted_at is not None:
        return "deleted"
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
        # Submitted by the deadline (or a researcher's submit now), not by the participant.
        return "timed out" if session is not None and session.auto_submitted else "answering"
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

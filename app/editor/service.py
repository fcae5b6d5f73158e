"""The timed session editor: its clock, autosaves, static checks, test runs and submission.

Functions take the database session first and never commit; the request (or the deadline
scheduler) commits. A submission is a conditional UPDATE of the session's status, so the
participant's click, the scheduler and a second web process can race without a double.
"""

from __future__ import annotations

import json
import logging
import random
from dataclasses import asdict, dataclass
from datetime import datetime, timedelta
from functools import cache
from pathlib import Path
from typing import Any

from sqlalchemy import func, or_, select, update
from sqlalchemy.orm import Session
from sqlalchemy.orm.attributes import set_committed_value

from app.core.config import Settings
from app.core.db import PROJECT_ROOT, utcnow
from app.core.errors import Conflict, TooMany
from app.core.hashing import text_sha256
from app.models import (
    AuditEvent,
    CodeSnapshot,
    Page,
    PageEvent,
    Participant,
    Run,
    RunBatch,
    SessionStatus,
    SnapshotReason,
    StudySession,
    Submission,
)
from app.models.run import RunKind
from app.rl.domains.registry import get_domain
from app.rl.hooks import HookError, check_source
from app.rl.limits import limits_for
from app.rl.runs import RunRequest
from app.runs.service import (
    ACTIVE,
    cancel_session_runs,
    create_test_run,
    last_worker_seen,
    updated,
    workers_alive,
)
from app.studies.schemas import Group, StudyFile, asset_name

log = logging.getLogger(__name__)
NO_WORKER_MESSAGE = (
    "No worker is running, so test runs cannot start; the researcher has been notified. "
    "Your code is saved; try again in a few minutes."
)
TEMPLATES_DIR = PROJECT_ROOT / "study_assets" / "templates"
BASELINES_DIR = PROJECT_ROOT / "study_assets" / "baselines"
SUBMITTED = "This session has been submitted; your last saved code was kept."
STALE_RUN = (
    "Another tab or computer saved newer code for this session; reload the page to get it "
    "(what you typed here is kept in this browser)."
)
DEADLINE_GRACE_SECONDS = 5.0
"""Saves still land this long after the deadline (the browser's last save is on its way)."""
CONDITION_TITLES = {
    "QA": "Abstraction",
    "QR": "Reward shaping",
    "QS": "Similarities",
    "QRS": "Shaping and similarities",
    "Q": "Baseline",
}


@dataclass(frozen=True)
class StaticError:
    """Why a run did not start: a mistake found without running the code (with its line), or no
    worker to run it (kind "unavailable")."""

    kind: str
    message: str
    line: int | None

    def as_dict(self) -> dict[str, Any]:
        """Plain data for the page."""
        return {"kind": self.kind, "message": self.message, "line": self.line}


def template_path(domain_id: str, condition: str, tile_coding: bool) -> Path:
    """The file a participant starts from (tile coding has its own QA template)."""
    return TEMPLATES_DIR / get_domain(domain_id).name / f"{asset_name(condition, tile_coding)}.py"


def template_source(domain_id: str, condition: str, tile_coding: bool) -> str:
    """The starting file's text."""
    return template_path(domain_id, condition, tile_coding).read_text(encoding="utf-8")


def start_editing(session: StudySession, now: datetime | None = None) -> None:
    """Open the editor: the clock starts the first time only."""
    if session.status not in (SessionStatus.WAITING, SessionStatus.OPEN):
        return
    now = now or utcnow()
    session.status = SessionStatus.EDITING.value
    session.started_at = now
    if session.time_limit_seconds is not None:
        session.deadline_at = now + timedelta(seconds=session.time_limit_seconds)


def remaining_seconds(session: StudySession, now: datetime | None = None) -> float | None:
    """Seconds left on the clock (frozen while paused); None without a time limit."""
    if session.deadline_at is None:
        return None
    at = session.paused_at or now or utcnow()
    return max(0.0, (session.deadline_at - at).total_seconds())


def accepts_code(session: StudySession, now: datetime) -> bool:
    """True while the session takes saves: editing, and not past the deadline's grace."""
    if session.status != SessionStatus.EDITING:
        return False
    if session.deadline_at is None or session.paused_at is not None:
        return True
    return now <= session.deadline_at + timedelta(seconds=DEADLINE_GRACE_SECONDS)


def check_size(source: str, settings: Settings) -> None:
    """Refuse code over the size cap, saying how large it is and what is allowed."""
    size = len(source.encode())
    if size > settings.code_max_bytes:
        raise ValueError(
            f"Your code is {size:,} bytes; the limit is {settings.code_max_bytes:,} "
            "bytes. Remove something (large tables or data) and try again."
        )


def last_snapshot(db: Session, session_id: int) -> CodeSnapshot | None:
    """The most recent saved code of the session."""
    return db.scalar(
        select(CodeSnapshot)
        .where(CodeSnapshot.session_id == session_id)
        .order_by(CodeSnapshot.id.desc())
        .limit(1)
    )


@dataclass(frozen=True)
class Saved:
    """What became of a save: whether its code is now the session's current code, and that code."""

    kept: bool
    snapshot: CodeSnapshot | None
    """The current code's snapshot (None while the template was never saved)."""


def save_code(
    db: Session,
    session: StudySession,
    source: str,
    seq: int,
    reason: SnapshotReason,
    settings: Settings,
    now: datetime | None = None,
) -> Saved:
    """Store the code as the session's current code if its sequence number is the newest.

    An autosave must carry a number above the last stored (a late one, or a second tab's at the
    same number, is not kept); a run or a submission may carry the last one itself, since the
    page saves just before. Which save is current is decided by one conditional UPDATE of the
    session, so concurrent saves cannot move ``last_seq`` backwards or keep the older code, and
    none lands once the session is submitted. Unchanged code makes no new snapshot.
    Raises Conflict once the session no longer takes code, ValueError over the size cap.
    """
    now = now or utcnow()
    check_size(source, settings)
    if not accepts_code(session, now):
        raise Conflict(SUBMITTED, "/s/")
    if not claim_seq(db, session, seq, strictly_newer=reason == SnapshotReason.AUTOSAVE, now=now):
        db.refresh(session)
        if not accepts_code(session, now):
            raise Conflict(SUBMITTED, "/s/")
        return Saved(kept=False, snapshot=last_snapshot(db, session.id))
    previous = last_snapshot(db, session.id)
    if previous is not None and previous.source == source and reason == SnapshotReason.AUTOSAVE:
        return Saved(kept=True, snapshot=previous)
    snapshot = CodeSnapshot(
        session_id=session.id,
        seq=seq,
        reason=reason.value,
        source=source,
        sha256=text_sha256(source),
        saved_at=now,
    )
    db.add(snapshot)
    db.flush()
    return Saved(kept=True, snapshot=snapshot)


def claim_seq(db: Session, session: StudySession, seq: int, strictly_newer: bool, now: datetime) -> bool:
    """Make ``seq`` the session's last sequence number if it is the newest and the session still
    takes code: one conditional UPDATE (it also locks the row until the commit, so the snapshot
    this save then adds is ordered after any concurrent one's). True if it did."""
    newest = StudySession.last_seq < seq if strictly_newer else StudySession.last_seq <= seq
    cutoff = now - timedelta(seconds=DEADLINE_GRACE_SECONDS)
    done = updated(
        db,
        update(StudySession)
        .where(
            StudySession.id == session.id,
            StudySession.status == SessionStatus.EDITING,
            or_(
                StudySession.deadline_at.is_(None),
                StudySession.paused_at.is_not(None),
                StudySession.deadline_at >= cutoff,
            ),
            newest,
        )
        .values(last_seq=seq)
        .execution_options(synchronize_session=False),
    )
    if done:
        set_committed_value(session, "last_seq", seq)
    return done == 1


def current_source(db: Session, session: StudySession, group: Group) -> str:
    """The code to show: the last saved, or the template."""
    snapshot = last_snapshot(db, session.id)
    return snapshot.source if snapshot is not None else starting_source(db, session, group)


def starting_source(db: Session, session: StudySession, group: Group) -> str:
    """The code the session's participant starts from: the condition's template (the group's tile
    coding has its own QA), or for QRS after QR and QS sessions, the participant's own two."""
    if session.condition == "QRS":
        own = own_submissions(db, session, ("QR", "QS"))
        if len(own) == 2:
            return qrs_from(own["QR"], own["QS"])
    return template_source(session.domain, session.condition, group.tile_coding)


def own_submissions(db: Session, session: StudySession, conditions: tuple[str, ...]) -> dict[str, Submission]:
    """The participant's earlier submissions of these conditions, by condition."""
    rows = db.execute(
        select(StudySession.condition, Submission)
        .join(Submission, Submission.session_id == StudySession.id)
        .where(
            StudySession.participant_id == session.participant_id,
            StudySession.number < session.number,
            StudySession.condition.in_(conditions),
        )
    ).all()
    return {condition: submission for condition, submission in rows}


def qrs_from(shaping: Submission, similarities: Submission) -> str:
    """A QRS file that starts as the participant's own QR and QS submissions, one after the other."""
    return (
        "# Shaping and similarities (QRS), starting from your own two submissions: your reward\n"
        "# shaping first, then your similarities. Both functions must be in this file; rename a\n"
        "# helper that the two files both define before you run it.\n\n"
        f"{shaping.source.rstrip()}\n\n\n"
        "# --- your similarities -------------------------------------------------------------\n\n"
        f"{similarities.source.rstrip()}\n"
    )


def static_check(source: str, condition: str, tile_coding: bool) -> StaticError | None:
    """Syntax, the required functions and their parameters, without running anything."""
    try:
        check_source(source, condition, tile_coding)
    except HookError as error:
        return StaticError(error.kind, error.message, error.line)
    except (RecursionError, MemoryError, ValueError):
        return StaticError("syntax", "This file is too deeply nested to read.", None)
    return None


def check_run_rate(db: Session, session: StudySession, settings: Settings, now: datetime) -> None:
    """Refuse a run beyond the participant's per-minute allowance (counted in the database,
    so every web process shares it)."""
    since = now - timedelta(seconds=60)
    times = db.scalars(
        select(Run.queued_at)
        .where(Run.session_id == session.id, Run.queued_at > since)
        .order_by(Run.queued_at)
    ).all()
    if len(times) >= settings.runs_per_minute:
        wait = max(1.0, (times[0] + timedelta(seconds=60) - now).total_seconds())
        raise TooMany(
            f"You have started {len(times)} runs in the last minute; wait {wait:.0f} s before the next.", wait
        )


def run_request(session: StudySession, study: StudyFile, group: Group, source: str) -> RunRequest:
    """The participant's test run: the study's test procedure, a fresh seed, a replay at the end."""
    return RunRequest(
        domain=session.domain,
        condition=session.condition,
        source=source,
        procedure=study.procedures.test,
        seed=random.SystemRandom().randrange(2**31),
        tile_coding=group.tile_coding,
        options=dict(group.options),
        replay=True,
    )


def start_run(
    db: Session,
    session: StudySession,
    study: StudyFile,
    group: Group,
    source: str,
    seq: int,
    settings: Settings,
    now: datetime | None = None,
) -> Run | StaticError:
    """Save, check statically, then queue a sandboxed test run (cancelling the session's last)."""
    now = now or utcnow()
    if not save_code(db, session, source, seq, SnapshotReason.RUN, settings, now).kept:
        raise Conflict(STALE_RUN)
    error = static_check(source, session.condition, group.tile_coding)
    if error is not None:
        return error
    check_run_rate(db, session, settings, now)
    if not workers_alive(db, settings.worker_silent_after_seconds, now):
        log.error("a test run was refused: no worker has been seen since %s", last_worker_seen(db))
        return StaticError("unavailable", NO_WORKER_MESSAGE, None)
    request = run_request(session, study, group, source)
    limits = limits_for(session.domain, request.procedure).as_dict()
    return create_test_run(db, request, limits, session_id=session.id)


def submit(
    db: Session,
    session: StudySession,
    participant: Participant,
    group: Group,
    automatic: bool,
    now: datetime | None = None,
    by: tuple[str, str] | None = ("scheduler", "the deadline passed"),
) -> Submission | None:
    """Submit the session's last saved code (its template if none was saved); None if it was already
    submitted. The participant stays on the editor page: the flow moves them on. ``by`` is who
    submitted an automatic submission and why (the audit log's actor and reason); None when the
    caller writes the audit row itself."""
    now = now or utcnow()
    changed = updated(
        db,
        update(StudySession)
        .where(StudySession.id == session.id, StudySession.status == SessionStatus.EDITING)
        .values(status=SessionStatus.SUBMITTED.value, submitted_at=now, auto_submitted=automatic),
    )
    if not changed:
        return None
    db.refresh(session)
    snapshot = last_snapshot(db, session.id)
    source = snapshot.source if snapshot is not None else starting_source(db, session, group)
    submission = Submission(
        session_id=session.id,
        snapshot_id=snapshot.id if snapshot else None,
        source=source,
        sha256=text_sha256(source),
        automatic=automatic,
        submitted_at=now,
    )
    db.add(submission)
    cancel_session_runs(db, session.id)
    db.execute(
        update(PageEvent)
        .where(
            PageEvent.participant_id == participant.id,
            PageEvent.session_id == session.id,
            PageEvent.page == Page.EDITOR,
            PageEvent.submitted_at.is_(None),
        )
        .values(submitted_at=now)
    )
    if automatic and by is not None:
        actor, reason = by
        audit(db, session, actor, "auto_submit", reason)
    db.flush()
    return submission


def overdue_sessions(db: Session, now: datetime | None = None) -> list[StudySession]:
    """Every running session past its deadline and grace."""
    now = now or utcnow()
    cutoff = now - timedelta(seconds=DEADLINE_GRACE_SECONDS)
    return list(
        db.scalars(
            select(StudySession).where(
                StudySession.status == SessionStatus.EDITING,
                StudySession.deadline_at <= cutoff,
                StudySession.paused_at.is_(None),
            )
        ).all()
    )


def is_overdue(session: StudySession, now: datetime | None = None) -> bool:
    """True when the session is still editing past its deadline and grace (a request found it late)."""
    return session.status == SessionStatus.EDITING and not accepts_code(session, now or utcnow())


def audit(
    db: Session,
    session: StudySession,
    actor: str,
    action: str,
    reason: str,
    detail: dict[str, Any] | None = None,
) -> None:
    """One audit event about a session."""
    participant = db.get_one(Participant, session.participant_id)
    db.add(
        AuditEvent(
            actor=actor,
            action=action,
            participant_id=participant.id,
            session_id=session.id,
            study_version_id=participant.study_version_id,
            reason=reason.strip(),
            detail=detail,
        )
    )


def baseline_name(domain_id: str, procedure: str, options: dict[str, bool] | None = None) -> str:
    """The baseline file of a domain, procedure and study options: the options that differ
    from the domain's defaults are in the name (``pursuit-v1-test-study_timing.json``;
    ``no_`` before an option that is on by default and switched off)."""
    defaults = asdict(get_domain(domain_id).default_options())
    changed = sorted(name for name, value in (options or {}).items() if defaults.get(name) != value)
    parts = [name if (options or {})[name] else f"no_{name}" for name in changed]
    return "-".join([domain_id, procedure, *parts]) + ".json"


def baseline_curve(
    domain_id: str, procedure: str, options: dict[str, bool] | None = None
) -> dict[str, list[float]]:
    """The baseline Q agent's curve for a test procedure and a group's options (study assets)."""
    return _baseline_curve(baseline_name(domain_id, procedure, options))


@cache
def _baseline_curve(filename: str) -> dict[str, list[float]]:
    """A baseline file's curve (none if the file is missing)."""
    path = BASELINES_DIR / filename
    if not path.exists():
        return {"games": [], "score": []}
    batches = json.loads(path.read_text())["batches"]
    return {"games": [b["games"] for b in batches], "score": [b["score"] for b in batches]}


def session_runs(db: Session, session_id: int) -> list[Run]:
    """The session's test runs, oldest first."""
    return list(
        db.scalars(
            select(Run).where(Run.session_id == session_id, Run.kind == RunKind.TEST).order_by(Run.id)
        ).all()
    )


def run_curve(db: Session, run_id: int) -> dict[str, list[float]]:
    """A test run's stored points (its only repetition)."""
    rows = db.execute(
        select(RunBatch.games, RunBatch.score)
        .where(RunBatch.run_id == run_id)
        .order_by(RunBatch.repetition, RunBatch.index)
    ).all()
    return {"games": [row[0] for row in rows], "score": [row[1] for row in rows]}


def run_summary(db: Session, run: Run) -> dict[str, Any]:
    """A run as the editor page shows it."""
    return {
        "id": run.id,
        "status": run.status,
        **run_curve(db, run.id),
        "error": run.participant_error(),
        "average": run.average,
        "asymptotic": run.asymptotic,
        "replay": run.has_replay,
    }


def active_run_id(db: Session, session_id: int) -> int | None:
    """The session's run still queued or running, if any."""
    return db.scalar(select(func.max(Run.id)).where(Run.session_id == session_id, Run.status.in_(ACTIVE)))

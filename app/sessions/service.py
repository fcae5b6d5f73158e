"""The session controls researchers have (pause, resume, extend, submit now, reopen), each
written to the audit log as one row naming who did it, why, and the session before and after.

Functions take the database session first and never commit. They raise ValueError for a
missing reason or a bad number of minutes, and Conflict when the session's state does not
allow the action.
"""

from __future__ import annotations

from collections.abc import Callable
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.errors import Conflict
from app.core.timestamps import iso_utc
from app.editor import service as editor
from app.models import (
    Evaluation,
    Participant,
    SessionStatus,
    StudySession,
    StudyVersion,
    Submission,
)
from app.participation.service import return_to_editor, submit_session
from app.studies.service import study_of

ACTIONS = ("pause", "resume", "extend", "submit", "reopen")
MAX_MINUTES = 600


def change_session(
    db: Session,
    participant: Participant,
    session: StudySession,
    action: str,
    actor: str,
    reason: str,
    minutes: float = 0.0,
    now: datetime | None = None,
) -> None:
    """Apply one control to the session and audit it, with its state before and after."""
    if action not in ACTIONS:
        raise ValueError(f"unknown action {action!r}; one of {', '.join(ACTIONS)}")
    reason = require_reason(reason)
    now = now or utcnow()
    before = session_state(db, participant, session)
    CONTROLS[action](db, participant, session, minutes, (actor, reason), now)
    db.flush()
    after = session_state(db, participant, session)
    detail: dict[str, Any] = {"before": before, "after": after}
    if action in ("extend", "reopen"):
        detail["minutes"] = minutes
    editor.audit(db, session, actor, action, reason, detail)


def require_reason(reason: str) -> str:
    """The reason, stripped; a researcher's change to a session needs one, for the audit log."""
    if not reason.strip():
        raise ValueError("Give a reason: it goes into the audit log.")
    return reason.strip()[:1000]


def session_state(db: Session, participant: Participant, session: StudySession) -> dict[str, Any]:
    """What a control can change, as the audit log records it."""
    submission = db.scalar(select(Submission).where(Submission.session_id == session.id))
    return {
        "status": session.status,
        "page": participant.page,
        "deadline_at": iso_utc(session.deadline_at),
        "paused_at": iso_utc(session.paused_at),
        "paused_seconds": round(session.paused_seconds, 3),
        "submitted_at": iso_utc(session.submitted_at),
        "submission_sha256": None if submission is None else submission.sha256,
    }


Who = tuple[str, str]
"""The actor and the reason."""


def pause(
    db: Session, participant: Participant, session: StudySession, minutes: float, who: Who, now: datetime
) -> None:
    """Stop the session's clock."""
    if session.paused_at is not None or session.status != SessionStatus.EDITING:
        raise Conflict("Only a running clock can be paused.")
    session.paused_at = now


def resume(
    db: Session, participant: Participant, session: StudySession, minutes: float, who: Who, now: datetime
) -> None:
    """Restart a paused clock; the deadline moves on by the pause's length."""
    if session.paused_at is None:
        raise Conflict("The clock is not paused.")
    paused = (now - session.paused_at).total_seconds()
    session.paused_seconds += paused
    if session.deadline_at is not None:
        session.deadline_at += timedelta(seconds=paused)
    session.paused_at = None


def extend(
    db: Session, participant: Participant, session: StudySession, minutes: float, who: Who, now: datetime
) -> None:
    """Give a running, timed session more time."""
    if session.status != SessionStatus.EDITING or session.deadline_at is None:
        raise Conflict("Only a running, timed session can be extended.")
    check_minutes(minutes)
    session.deadline_at += timedelta(minutes=minutes)


def submit_now(
    db: Session, participant: Participant, session: StudySession, minutes: float, who: Who, now: datetime
) -> None:
    """Submit the session's last saved code and move the participant on, as the deadline would."""
    study = study_of(db.get_one(StudyVersion, participant.study_version_id))
    # by=None: change_session writes the one audit row, with the state before and after.
    if not submit_session(db, participant, study, session, automatic=True, now=now, by=None):
        raise Conflict("This session is not open in the editor: there is nothing to submit.")


def reopen(
    db: Session, participant: Participant, session: StudySession, minutes: float, who: Who, now: datetime
) -> None:
    """Send the participant back to the session's editor with ``minutes`` on a timed clock.

    Only the participant's current session, submitted and with its questionnaires still to
    come, can be reopened; its submission is withdrawn (the history keeps the code) and a
    new one is made when the session is submitted again. Questionnaire answers already
    given are kept.
    """
    if session.status != SessionStatus.SUBMITTED or participant.session_number != session.number:
        raise Conflict(
            "Only the participant's current session, submitted and with its questionnaires still to "
            "answer, can be reopened."
        )
    if participant.withdrawn_at is not None or participant.deleted_at is not None:
        raise Conflict("The participant has withdrawn: their sessions cannot be reopened.")
    submission = db.scalar(select(Submission).where(Submission.session_id == session.id))
    if submission is not None and db.scalar(
        select(Evaluation.id).where(Evaluation.submission_id == submission.id).limit(1)
    ):
        raise Conflict("This submission has been evaluated; reopening it would orphan its scores.")
    if session.time_limit_seconds is not None:
        check_minutes(minutes)
        session.deadline_at = now + timedelta(minutes=minutes)
    db.execute(delete(Submission).where(Submission.session_id == session.id))
    session.status = SessionStatus.EDITING.value
    session.submitted_at = None
    session.auto_submitted = False
    session.paused_at = None
    return_to_editor(participant)


def check_minutes(minutes: float) -> None:
    """An extension or a reopened clock is more than 0 and at most MAX_MINUTES minutes."""
    if not 0 < minutes <= MAX_MINUTES:
        raise ValueError(f"Give more than 0 and at most {MAX_MINUTES} minutes.")


Control = Callable[[Session, Participant, StudySession, float, Who, datetime], None]
CONTROLS: dict[str, Control] = {
    "pause": pause,
    "resume": resume,
    "extend": extend,
    "submit": submit_now,
    "reopen": reopen,
}

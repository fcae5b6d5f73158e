"""A participant as researchers see them, and the session controls (each audited)."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.errors import Conflict
from app.editor import service as editor
from app.models import (
    CodeSnapshot,
    LikertAnswer,
    Participant,
    Run,
    SessionStatus,
    Study,
    StudySession,
    StudyVersion,
    TlxResponse,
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


def participant_of(db: Session, slug: str, number: int) -> Participant | None:
    """Participant ``number`` (their row id, as in P0007) if they belong to the study ``slug``."""
    return db.scalar(
        select(Participant).join(StudyVersion).join(Study).where(Participant.id == number, Study.slug == slug)
    )


def session_of(db: Session, participant: Participant, number: int) -> StudySession | None:
    """The participant's session ``number``."""
    mine = select(StudySession).where(StudySession.participant_id == participant.id)
    return db.scalar(mine.where(StudySession.number == number))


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


def session_view(db: Session, session: StudySession, now: datetime) -> SessionView:
    """One session's clock, runs, editing history's length and questionnaire answers."""
    snapshots = db.scalar(select(func.count()).where(CodeSnapshot.session_id == session.id)) or 0
    answers = select(LikertAnswer).where(LikertAnswer.session_id == session.id)
    return SessionView(
        session,
        editor.remaining_seconds(session, now) if session.status == SessionStatus.EDITING else None,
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

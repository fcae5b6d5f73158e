"""The session clock: pause, resume and extend move the deadline, each with its reason in the audit log."""

from __future__ import annotations

from datetime import timedelta

import pytest
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.errors import Conflict
from app.editor import service
from app.models import AuditEvent, SessionStatus, StudySession
from app.participation.service import submit_due_sessions
from tests.fixtures.web import enrol_committed, load_bundled

pytestmark = pytest.mark.db


def editing_session(db: Session) -> StudySession:
    """A demo participant's first session with its clock running."""
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    session = db.scalar(
        select(StudySession).where(
            StudySession.participant_id == enrolled.participant.id, StudySession.number == 1
        )
    )
    assert session is not None
    service.start_editing(session)
    db.commit()
    return session


def test_the_clock_starts_once_with_the_studys_limit(db: Session) -> None:
    session = editing_session(db)
    assert session.status == SessionStatus.EDITING and session.deadline_at is not None
    assert session.started_at is not None
    assert session.deadline_at - session.started_at == timedelta(minutes=10)
    first = session.deadline_at
    service.start_editing(session)
    assert session.deadline_at == first


def test_a_pause_freezes_the_time_left_and_moves_the_deadline_on_resume(db: Session) -> None:
    session = editing_session(db)
    now = utcnow()
    left = service.remaining_seconds(session, now)
    service.pause(db, session, "researcher:1", "fire alarm", now=now)
    assert service.remaining_seconds(session, now + timedelta(minutes=3)) == left
    assert submit_due_sessions(db, now + timedelta(hours=1)) == [], "a paused clock never runs out"
    deadline = session.deadline_at
    assert deadline is not None
    service.resume(db, session, "researcher:1", "back", now=now + timedelta(minutes=3))
    assert session.deadline_at == deadline + timedelta(minutes=3) and session.paused_at is None
    assert session.paused_seconds == pytest.approx(180)
    with pytest.raises(Conflict):
        service.resume(db, session, "researcher:1", "again")
    db.commit()
    actions = db.scalars(
        select(AuditEvent.action).where(AuditEvent.session_id == session.id).order_by(AuditEvent.id)
    ).all()
    assert actions == ["pause", "resume"]


def test_an_extension_needs_a_reason_and_a_sensible_length(db: Session) -> None:
    session = editing_session(db)
    deadline = session.deadline_at
    assert deadline is not None
    with pytest.raises(ValueError, match="reason"):
        service.extend(db, session, "researcher:1", 5, "  ")
    with pytest.raises(ValueError, match="600"):
        service.extend(db, session, "researcher:1", 0, "nothing")
    service.extend(db, session, "researcher:1", 5, "the worker queue was long")
    db.commit()
    assert session.deadline_at == deadline + timedelta(minutes=5)
    event = db.scalar(select(AuditEvent).where(AuditEvent.action == "extend"))
    assert event is not None and event.reason == "the worker queue was long"
    assert event.detail == {"minutes": 5}

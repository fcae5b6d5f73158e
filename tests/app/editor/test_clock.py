"""The session clock: it starts once, with the study's limit (researchers' controls: tests/app/sessions)."""

from __future__ import annotations

from datetime import timedelta

import pytest
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.editor import service
from app.models import SessionStatus, StudySession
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

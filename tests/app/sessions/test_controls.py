"""The session controls: pause, resume and extend move the deadline, submit now and reopen move
the participant, each with its reason and the session before and after in one audit row."""

from __future__ import annotations

from datetime import timedelta

import pytest
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.errors import Conflict
from app.editor import service as editor
from app.models import (
    AuditEvent,
    CodeSnapshot,
    Evaluation,
    Participant,
    SessionStatus,
    StudySession,
    Submission,
)
from app.participation.service import leave_page, submit_due_sessions
from app.sessions.service import change_session
from app.studies.service import study_of
from tests.fixtures.web import enrol_committed, load_bundled

pytestmark = pytest.mark.db
ACTOR = "researcher:1"


def editing(db: Session, study: str = "demo") -> tuple[Participant, StudySession]:
    """A participant of ``study`` whose first session's clock is running."""
    participant = enrol_committed(db, load_bundled(db, study))[0].participant
    session = db.scalars(
        select(StudySession).where(StudySession.participant_id == participant.id, StudySession.number == 1)
    ).one()
    editor.start_editing(session)
    participant.page = "editor"
    db.commit()
    return participant, session


def audit_rows(db: Session) -> list[AuditEvent]:
    return list(db.scalars(select(AuditEvent).order_by(AuditEvent.id)))


def test_a_pause_freezes_the_time_left_and_moves_the_deadline_on_resume(db: Session) -> None:
    participant, session = editing(db)
    now = utcnow()
    left = editor.remaining_seconds(session, now)
    change_session(db, participant, session, "pause", ACTOR, "fire alarm", now=now)
    assert editor.remaining_seconds(session, now + timedelta(minutes=3)) == left
    assert submit_due_sessions(db, now + timedelta(hours=1)) == [], "a paused clock never runs out"
    deadline = session.deadline_at
    assert deadline is not None
    change_session(db, participant, session, "resume", ACTOR, "back", now=now + timedelta(minutes=3))
    assert session.deadline_at == deadline + timedelta(minutes=3) and session.paused_at is None
    assert session.paused_seconds == pytest.approx(180)
    with pytest.raises(Conflict):
        change_session(db, participant, session, "resume", ACTOR, "again")
    db.commit()
    pause, resume = audit_rows(db)
    assert (pause.action, pause.reason, resume.action, resume.reason) == (
        "pause",
        "fire alarm",
        "resume",
        "back",
    )
    assert pause.detail is not None and resume.detail is not None
    assert pause.detail["before"]["paused_at"] is None and pause.detail["after"]["paused_at"] is not None
    assert resume.detail["before"]["deadline_at"] != resume.detail["after"]["deadline_at"]
    assert resume.detail["after"]["paused_seconds"] == pytest.approx(180)


def test_an_extension_needs_a_reason_and_a_sensible_length(db: Session) -> None:
    participant, session = editing(db)
    deadline = session.deadline_at
    assert deadline is not None
    with pytest.raises(ValueError, match="reason"):
        change_session(db, participant, session, "extend", ACTOR, "  ", 5)
    with pytest.raises(ValueError, match="600"):
        change_session(db, participant, session, "extend", ACTOR, "nothing", 0)
    with pytest.raises(ValueError, match="unknown action"):
        change_session(db, participant, session, "explode", ACTOR, "why not", 5)
    change_session(db, participant, session, "extend", ACTOR, "the worker queue was long", 5)
    db.commit()
    assert session.deadline_at == deadline + timedelta(minutes=5)
    (event,) = audit_rows(db)
    assert (event.action, event.reason) == ("extend", "the worker queue was long")
    assert event.detail is not None and event.detail["minutes"] == 5


def submitted(
    db: Session, source: str = "def similar(state, action):\n    return []\n"
) -> tuple[Participant, StudySession]:
    """A demo participant who saved ``source`` and submitted session 1: on the TLX page."""
    participant, session = editing(db)
    db.add(CodeSnapshot(session_id=session.id, seq=1, reason="autosave", source=source, sha256="a" * 64))
    db.flush()
    change_session(db, participant, session, "submit", ACTOR, "had to leave")
    db.commit()
    assert session.status == SessionStatus.SUBMITTED and participant.page == "tlx"
    return participant, session


def test_submit_now_writes_one_audit_row_with_the_submission_before_and_after(db: Session) -> None:
    _, session = submitted(db)
    (event,) = audit_rows(db)
    assert (event.action, event.actor, event.reason) == ("submit", ACTOR, "had to leave")
    assert event.detail is not None
    assert event.detail["before"]["submission_sha256"] is None
    submission = db.scalars(select(Submission).where(Submission.session_id == session.id)).one()
    assert event.detail["after"]["submission_sha256"] == submission.sha256
    assert (event.detail["before"]["page"], event.detail["after"]["page"]) == ("editor", "tlx")


def test_reopening_sends_the_participant_back_to_the_editor_with_a_fresh_clock(db: Session) -> None:
    participant, session = submitted(db)
    now = utcnow()
    change_session(db, participant, session, "reopen", ACTOR, "the browser crashed", 15, now=now)
    db.commit()
    assert participant.page == "editor" and session.status == SessionStatus.EDITING
    assert session.deadline_at == now + timedelta(minutes=15) and session.submitted_at is None
    assert db.scalar(select(Submission).where(Submission.session_id == session.id)) is None
    assert editor.current_source(db, session, study_of(load_bundled(db, "demo")).groups[0]).startswith(
        "def similar"
    )
    event = audit_rows(db)[-1]
    assert event.action == "reopen" and event.detail is not None
    assert event.detail["before"]["status"] == "submitted" and event.detail["after"]["status"] == "editing"
    assert event.detail["before"]["submission_sha256"] and event.detail["after"]["submission_sha256"] is None
    change_session(db, participant, session, "submit", ACTOR, "done now")
    db.commit()
    assert participant.page == "tlx" and session.status == SessionStatus.SUBMITTED
    assert db.scalar(select(Submission).where(Submission.session_id == session.id)) is not None


def test_only_a_current_submitted_session_can_be_reopened(db: Session) -> None:
    participant, session = editing(db)
    with pytest.raises(Conflict, match="Only the participant's current session"):
        change_session(db, participant, session, "reopen", ACTOR, "too early", 10)
    change_session(db, participant, session, "submit", ACTOR, "time")
    with pytest.raises(ValueError, match="600"):
        change_session(db, participant, session, "reopen", ACTOR, "too long", 601)
    study = study_of(load_bundled(db, "demo"))
    while participant.page != "wait":
        leave_page(db, participant, study, session)
    assert session.status == SessionStatus.DONE
    with pytest.raises(Conflict, match="Only the participant's current session"):
        change_session(db, participant, session, "reopen", ACTOR, "questionnaires done", 10)


def test_an_evaluated_submission_is_not_reopened(db: Session) -> None:
    participant, session = submitted(db)
    submission = db.scalars(select(Submission).where(Submission.session_id == session.id)).one()
    db.add(
        Evaluation(
            domain=session.domain,
            condition=session.condition,
            procedure="evaluate",
            seed=1,
            repetitions=1,
            request={},
            engine_version="test-engine",
            submission_id=submission.id,
        )
    )
    db.commit()
    with pytest.raises(Conflict, match="evaluated"):
        change_session(db, participant, session, "reopen", ACTOR, "late", 10)
    assert session.status == SessionStatus.SUBMITTED

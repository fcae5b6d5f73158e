"""Moving a participant along the flow: advance over whole studies, and the moves time makes."""

from __future__ import annotations

from datetime import timedelta

import pytest
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.models import Page, Participant, SessionStatus, StudySession, StudyVersion
from app.participation import service
from app.studies.service import load_study, study_of
from tests.fixtures.web import enrol_committed

pytestmark = pytest.mark.db


def study_text(*, tlx: bool = True, likert: bool = True, debrief: str | None = None, spacing: int = 0) -> str:
    """A two-session soccer study with the given pages switched on or off."""
    items = '[{ key = "clarity", text = "Clear?", left = "No", right = "Yes" }]' if likert else "[]"
    text = f"""
slug = "flow"
title = "The flow"
[consent]
version = "1"
text = "You agree."
[sessions]
time_limit_minutes = 10
spacing_days = {spacing}
[[groups]]
key = "soccer"
title = "Soccer"
domain = "soccer-v1"
conditions = ["QS", "QA"]
[tlx]
enabled = {"true" if tlx else "false"}
[likert]
version = "1"
items = {items}
"""
    return text + (f'[debrief]\ntext = "{debrief}"\n' if debrief else "")


def enrolled(db: Session, text: str) -> Participant:
    """A participant enrolled in the study of this text."""
    version = load_study(db, text)
    db.commit()
    return enrol_committed(db, version)[0].participant


def sessions_of(db: Session, participant: Participant) -> list[StudySession]:
    """The participant's sessions in order."""
    return list(
        db.scalars(
            select(StudySession)
            .where(StudySession.participant_id == participant.id)
            .order_by(StudySession.number)
        ).all()
    )


def walk(db: Session, participant: Participant) -> list[tuple[int, str]]:
    """Advance the participant to the end; every (session, page) they were on."""
    study = study_of(db.get_one(StudyVersion, participant.study_version_id))
    passed = [(participant.session_number, participant.page)]
    while participant.page != Page.DONE:
        service.advance(db, participant, study)
        passed.append((participant.session_number, participant.page))
    return passed


def test_advance_walks_a_whole_study_and_ends_each_session(db: Session) -> None:
    participant = enrolled(db, study_text(debrief="Thank you."))
    passed = walk(db, participant)
    each = ["wait", "tutorial", "editor", "tlx", "likert"]
    assert [page for _, page in passed] == ["consent", "demographics", *each, *each, "debrief", "done"]
    assert [number for number, page in passed if page == "tutorial"] == [1, 2]
    assert [session.status for session in sessions_of(db, participant)] == [SessionStatus.DONE] * 2


def test_the_next_session_opens_after_the_studys_spacing(db: Session) -> None:
    participant = enrolled(db, study_text(spacing=7))
    study = study_of(db.get_one(StudyVersion, participant.study_version_id))
    while participant.session_number == 1:
        service.advance(db, participant, study)
    first, second = sessions_of(db, participant)
    assert participant.page == Page.WAIT and first.status == SessionStatus.DONE
    assert second.opens_at is not None
    assert timedelta(days=6.99) < second.opens_at - utcnow() <= timedelta(days=7)


def test_without_a_tlx_likert_or_debrief_a_session_is_the_tutorial_and_the_editor(db: Session) -> None:
    participant = enrolled(db, study_text(tlx=False, likert=False))
    each = ["wait", "tutorial", "editor"]
    assert [page for _, page in walk(db, participant)] == ["consent", "demographics", *each, *each, "done"]


def test_the_wait_page_is_left_when_the_session_opens(db: Session) -> None:
    participant = enrolled(db, study_text(spacing=7))
    study = study_of(db.get_one(StudyVersion, participant.study_version_id))
    for _ in ("consent", "demographics"):
        service.advance(db, participant, study)
    assert service.resolve_page(db, participant, study) == Page.TUTORIAL, "the first session is open"
    assert sessions_of(db, participant)[0].status == SessionStatus.OPEN
    while participant.page != Page.WAIT:
        service.advance(db, participant, study)
    assert service.resolve_page(db, participant, study) == Page.WAIT
    later = utcnow() + timedelta(days=8)
    assert service.resolve_page(db, participant, study, now=later) == Page.TUTORIAL


def test_a_withdrawn_participant_leaves_the_flow_from_any_page(db: Session) -> None:
    participant = enrolled(db, study_text())
    study = study_of(db.get_one(StudyVersion, participant.study_version_id))
    service.advance(db, participant, study)
    service.withdraw(db, participant, actor="test")
    assert participant.page == Page.WITHDRAWN and participant.withdrawn_at is not None
    with pytest.raises(ValueError, match="no page follows"):
        service.advance(db, participant, study)

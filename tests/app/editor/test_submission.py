"""Submitting a session: what is stored when nothing was saved, and where the participant goes next."""

from __future__ import annotations

import pytest
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.hashing import text_sha256
from app.editor import service
from app.models import Page, Participant, StudySession, Submission
from app.participation.service import advance, submit_session
from app.studies.schemas import StudyFile
from app.studies.service import study_of
from tests.fixtures.web import enrol_committed, load_bundled

pytestmark = pytest.mark.db


def expert_writing_tiles(db: Session) -> tuple[Participant, StudyFile, StudySession]:
    """Experiment 3's Pursuit expert whose first session is QA, written as tiles(state), in the editor."""
    version = load_bundled(db, "exp3-experts")
    # Eighteen enrolments give each of the three groups each of its six orders once.
    cohort = [enrolment.participant for enrolment in enrol_committed(db, version, 18)]
    participant = next(p for p in cohort if p.group_key == "pursuit" and p.condition_order[0] == "QA")
    session = db.scalar(
        select(StudySession).where(StudySession.participant_id == participant.id, StudySession.number == 1)
    )
    assert session is not None
    study = study_of(version)
    while participant.page != Page.EDITOR:
        advance(db, participant, study)
    service.start_editing(session)
    db.commit()
    return participant, study, session


def test_an_automatic_submission_without_saved_code_stores_the_groups_own_template(db: Session) -> None:
    participant, study, session = expert_writing_tiles(db)
    assert submit_session(db, participant, study, session, automatic=True)
    submission = db.scalar(select(Submission).where(Submission.session_id == session.id))
    assert submission is not None and submission.snapshot_id is None
    assert submission.source == service.template_source("pursuit-v1", "QA", tile_coding=True)
    assert "def tiles(state)" in submission.source and "def abstract(" not in submission.source
    assert submission.sha256 == text_sha256(submission.source)


def test_the_editor_shows_the_same_template_it_would_submit(db: Session) -> None:
    participant, study, session = expert_writing_tiles(db)
    shown = service.current_source(db, session, study.group(participant.group_key))
    assert submit_session(db, participant, study, session, automatic=False)
    submission = db.scalar(select(Submission).where(Submission.session_id == session.id))
    assert submission is not None and submission.source == shown


def test_a_submission_moves_the_participant_on_once(db: Session) -> None:
    participant, study, session = expert_writing_tiles(db)
    assert submit_session(db, participant, study, session, automatic=False)
    assert participant.page == Page.WAIT, "Experiment 3 asks no TLX and has no Likert items"
    assert participant.session_number == 2
    assert not submit_session(db, participant, study, session, automatic=True), "submitted once"
    assert (participant.page, participant.session_number) == (Page.WAIT, 2)


@pytest.mark.parametrize("group_key", ["soccer", "pursuit"])
def test_a_qrs_session_after_qr_and_qs_starts_from_the_participants_own_two(
    db: Session, group_key: str
) -> None:
    version = load_bundled(db, "exp3-experts")
    participant = next(
        e.participant for e in enrol_committed(db, version, 12) if e.participant.group_key == group_key
    )
    sessions = db.scalars(
        select(StudySession)
        .where(StudySession.participant_id == participant.id)
        .order_by(StudySession.number)
    ).all()
    group = study_of(version).group(group_key)
    domain = sessions[0].domain
    for session, condition in zip(sessions, ("QR", "QS", "QRS"), strict=True):
        session.condition = condition
    shaping = service.template_source(domain, "QR", False).replace("return 0.0", "return 0.25", 1)
    similar = service.template_source(domain, "QS", False)
    for session, source in ((sessions[0], shaping), (sessions[1], similar)):
        db.add(Submission(session_id=session.id, source=source, sha256=text_sha256(source)))
    db.flush()
    start = service.starting_source(db, sessions[2], group)
    assert shaping.rstrip() in start and similar.rstrip() in start
    assert start.index(shaping.rstrip()) < start.index(similar.rstrip())
    assert service.static_check(start, "QRS", False) is None, "the two together are a valid QRS file"
    other = enrol_committed(db, version)[0].participant
    strangers = db.scalars(select(StudySession).where(StudySession.participant_id == other.id)).all()
    strangers[-1].condition = "QRS"
    own = service.starting_source(db, strangers[-1], study_of(version).group(other.group_key))
    assert own == service.template_source(strangers[-1].domain, "QRS", False), "without their own QR and QS"

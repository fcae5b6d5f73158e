"""Deletion on request: every row recorded of the participant goes, a tombstone stays (the
study's counts and the balancing still add up), the audit log keeps its rows about them and
its chain stays whole, and neither their code nor their link signs in again."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi import FastAPI
from sqlalchemy import Engine, func, select
from sqlalchemy.orm import Session

from app.audit.service import check_chain
from app.core.db import make_session_factory
from app.experts.service import save_interview
from app.models import (
    AuditEvent,
    CodeSnapshot,
    Consent,
    Demographics,
    InterviewAnswer,
    PageEvent,
    Participant,
    Run,
    RunBatch,
    StudySession,
    Submission,
    SubmissionTag,
)
from app.participation.service import by_code, by_token
from app.researchers.service import create_researcher
from app.sessions.service import change_session
from app.studies.service import study_of, versions_of
from tests.fixtures.runs import make_batch, make_run
from tests.fixtures.web import Bot, enrol_committed, load_bundled, make_app, new_researcher, web_settings

pytestmark = pytest.mark.db
STUDY = "exp3-experts"


@pytest.fixture
def app(engine: Engine, tmp_path: Path) -> FastAPI:
    return make_app(web_settings(str(tmp_path)), make_session_factory(engine))


def recorded(app: FastAPI, db: Session) -> tuple[Participant, str, str]:
    """An expert who went through the intake in a browser, edited, ran, submitted session 1 and
    was interviewed and tagged; their id, code and link token."""
    version = load_bundled(db, STUDY)
    enrolled = enrol_committed(db, version, 2)[0]
    participant, token, code = enrolled.participant, enrolled.token, enrolled.code
    Bot(app).through_intake(f"/join/{token}")
    db.expire_all()
    session = db.scalars(select(StudySession).where(StudySession.participant_id == participant.id)).first()
    assert session is not None
    bot = Bot(app)
    bot.open(f"/join/{token}")
    bot.submit("/s/tutorial", {})
    assert bot.path == "/s/editor"
    db.expire_all()
    db.add(CodeSnapshot(session_id=session.id, seq=1, reason="autosave", source="x = 1\n", sha256="b" * 64))
    run = make_run(session_id=session.id, status="succeeded")
    run.batches = [make_batch(index=i) for i in range(3)]
    db.add(run)
    change_session(db, participant, session, "pause", "researcher:1", "coffee")
    change_session(db, participant, session, "resume", "researcher:1", "back")
    change_session(db, participant, session, "submit", "researcher:1", "done")
    submission = db.scalars(select(Submission).where(Submission.session_id == session.id)).one()
    db.add(SubmissionTag(submission_id=submission.id, tag="symmetry"))
    interviewer = create_researcher(db, "interviewer", "a long password")
    save_interview(db, participant, study_of(version), {"effort": "a lot"}, interviewer.id, "researcher:1")
    db.commit()
    return participant, code, token


def rows_of(db: Session, participant_id: int) -> dict[str, int]:
    """How many rows of each kind the participant has."""
    sessions = select(StudySession.id).where(StudySession.participant_id == participant_id)
    runs = select(Run.id).where(Run.session_id.in_(sessions))

    def count(query: object) -> int:
        return int(db.scalar(query) or 0)  # type: ignore[call-overload]

    return {
        "sessions": count(
            select(func.count())
            .select_from(StudySession)
            .where(StudySession.participant_id == participant_id)
        ),
        "snapshots": count(
            select(func.count()).select_from(CodeSnapshot).where(CodeSnapshot.session_id.in_(sessions))
        ),
        "runs": count(select(func.count()).select_from(Run).where(Run.id.in_(runs))),
        "batches": count(select(func.count()).select_from(RunBatch).where(RunBatch.run_id.in_(runs))),
        "submissions": count(
            select(func.count()).select_from(Submission).where(Submission.session_id.in_(sessions))
        ),
        "tags": count(select(func.count()).select_from(SubmissionTag)),
        "visits": count(
            select(func.count()).select_from(PageEvent).where(PageEvent.participant_id == participant_id)
        ),
        "interview": count(select(func.count()).select_from(InterviewAnswer)),
        "consent": count(
            select(func.count()).select_from(Consent).where(Consent.participant_id == participant_id)
        ),
        "demographics": count(
            select(func.count())
            .select_from(Demographics)
            .where(Demographics.participant_id == participant_id)
        ),
    }


def test_a_deletion_removes_everything_recorded_and_keeps_a_tombstone_and_the_chain(
    app: FastAPI, db: Session
) -> None:
    participant, code, token = recorded(app, db)
    before = rows_of(db, participant.id)
    assert all(before[kind] > 0 for kind in before), before
    audit_before = db.scalar(select(func.count()).select_from(AuditEvent))
    researcher = new_researcher(app, db)
    page = f"/researcher/studies/{STUDY}/participants/{participant.id}"
    researcher.open(page)
    refused = researcher.submit(f"{page}/delete", {"reason": "asked by e-mail", "confirm": "P9999"})
    assert refused.status_code == 400 and f"type {participant.pseudonym}" in refused.text
    assert rows_of(db, participant.id) == before
    done = researcher.submit(
        f"{page}/delete", {"reason": "asked by e-mail, 2026-12-20", "confirm": participant.pseudonym}
    )
    assert done.status_code == 200 and "data is deleted" in done.text
    db.expire_all()
    assert set(rows_of(db, participant.id).values()) == {0}
    tombstone = db.get_one(Participant, participant.id)
    assert tombstone.deleted_at is not None and tombstone.withdrawn_at is not None
    assert by_code(db, code) is None and by_token(db, token) is None
    assert Bot(app).open(f"/join/{token}").status_code == 404, "the link no longer signs in"
    audit = db.scalars(select(AuditEvent).order_by(AuditEvent.id)).all()
    assert len(audit) == audit_before + 1, "the earlier rows stay, one row is added"
    last = audit[-1]
    assert (last.action, last.participant_id, last.reason) == (
        "delete_on_request",
        participant.id,
        "asked by e-mail, 2026-12-20",
    )
    assert (
        last.detail is not None
        and last.detail["removed"]["runs"] == 1
        and last.detail["removed"]["sessions"] == 3
    )
    assert any(row.action == "pause" and row.session_id is not None for row in audit), (
        "rows about sessions stay"
    )
    chain = check_chain(db)
    assert chain.broken_at is None and chain.chained == len(audit)
    ((_, enrolled),) = versions_of(db, STUDY)
    assert enrolled == 2, "the study's count still holds the tombstone"
    again = researcher.submit(f"{page}/delete", {"reason": "twice", "confirm": participant.pseudonym})
    assert again.status_code == 400 and "deleted already" in again.text


def test_the_other_participants_of_the_study_keep_everything(app: FastAPI, db: Session) -> None:
    participant, _, _ = recorded(app, db)
    other = db.scalars(select(Participant).where(Participant.id != participant.id)).one()
    sessions_before = db.scalar(
        select(func.count()).select_from(StudySession).where(StudySession.participant_id == other.id)
    )
    researcher = new_researcher(app, db)
    page = f"/researcher/studies/{STUDY}/participants/{participant.id}"
    researcher.open(page)
    researcher.submit(f"{page}/delete", {"reason": "request", "confirm": participant.pseudonym.lower()})
    db.expire_all()
    assert db.get_one(Participant, participant.id).deleted_at is not None, "the confirmation ignores case"
    after = db.scalar(
        select(func.count()).select_from(StudySession).where(StudySession.participant_id == other.id)
    )
    assert after == sessions_before == 3 and db.get_one(Participant, other.id).deleted_at is None

"""What researchers add to a participant's record in the browser: interview answers (as the
study's questions ask them), tags on submissions, and both exports; each change audited."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest
from fastapi import FastAPI
from sqlalchemy import Engine, select
from sqlalchemy.orm import Session

from app.core.db import make_session_factory
from app.editor.service import start_editing
from app.models import AuditEvent, InterviewAnswer, Participant, StudySession, SubmissionTag
from app.sessions.service import change_session
from tests.fixtures.web import Bot, enrol_committed, load_bundled, make_app, new_researcher, web_settings

pytestmark = pytest.mark.db
STUDY = "exp3-experts"


@pytest.fixture
def app(engine: Engine, tmp_path: Path) -> FastAPI:
    return make_app(web_settings(str(tmp_path)), make_session_factory(engine))


@pytest.fixture
def expert(db: Session) -> Participant:
    """An expert whose first session is submitted."""
    participant = enrol_committed(db, load_bundled(db, STUDY))[0].participant
    session = db.scalars(select(StudySession).where(StudySession.participant_id == participant.id)).first()
    assert session is not None
    start_editing(session)
    participant.page = "editor"
    change_session(db, participant, session, "submit", "researcher:1", "finished")
    db.commit()
    return participant


def opened(app: FastAPI, db: Session, participant: Participant) -> tuple[Bot, str]:
    bot = new_researcher(app, db)
    page = f"/researcher/studies/{STUDY}/participants/{participant.id}"
    bot.open(page)
    return bot, page


def test_the_interview_shows_the_studys_questions_and_keeps_the_answers(
    app: FastAPI, db: Session, expert: Participant
) -> None:
    bot, page = opened(app, db, expert)
    assert "How much effort did you invest" in bot.page.text  # type: ignore[union-attr]
    saved = bot.submit(
        f"{page}/interview", {"effort": "  A lot for QS.  ", "new_domain": "Try shaping first."}
    )
    assert saved.status_code == 200 and "The interview answers are saved." in saved.text
    assert "A lot for QS.</textarea>" in saved.text
    db.expire_all()
    answers = {row.question_key: row.answer for row in db.scalars(select(InterviewAnswer))}
    assert answers == {"effort": "A lot for QS.", "new_domain": "Try shaping first."}
    bot.submit(f"{page}/interview", {"effort": "", "new_domain": "Try shaping first."})
    db.expire_all()
    assert [row.question_key for row in db.scalars(select(InterviewAnswer))] == ["new_domain"], (
        "blank removes"
    )
    details = [
        row.detail
        for row in db.scalars(
            select(AuditEvent).where(AuditEvent.action == "interview").order_by(AuditEvent.id)
        )
    ]
    assert details == [{"questions": ["effort", "new_domain"]}, {"questions": ["effort"]}]
    exported = bot.client.get(f"/researcher/studies/{STUDY}/interview.csv")
    rows = list(csv.DictReader(io.StringIO(exported.text)))
    assert [(row["participant"], row["question_key"], row["answer"]) for row in rows] == [
        (expert.pseudonym, "new_domain", "Try shaping first.")
    ]


def test_a_study_without_interview_questions_refuses_answers(app: FastAPI, db: Session) -> None:
    participant = enrol_committed(db, load_bundled(db, "demo"))[0].participant
    bot = new_researcher(app, db)
    page = f"/researcher/studies/demo/participants/{participant.id}"
    bot.open(page)
    assert 'id="interview"' not in bot.page.text  # type: ignore[union-attr]
    refused = bot.submit(f"{page}/interview", {"effort": "x"})
    assert refused.status_code == 400 and "no interview questions" in refused.text


def test_tags_go_on_submissions_once_each_come_off_and_reach_the_export(
    app: FastAPI, db: Session, expert: Participant
) -> None:
    bot, page = opened(app, db, expert)
    tags = f"{page}/sessions/1/tags"
    bot.submit(tags, {"tag": "Symmetry", "note": "mirrors the board"})
    bot.submit(tags, {"tag": "symmetry", "note": "mirrors left and right"})
    added = bot.submit(tags, {"tag": "transitional"})
    assert (
        added.status_code == 200
        and '<span class="tag" title="mirrors left and right">symmetry</span>' in added.text
    )
    refused = bot.submit(tags, {"tag": "not/a tag!"})
    assert refused.status_code == 400 and "lower-case letters, digits and hyphens" in refused.text
    assert bot.submit(f"{page}/sessions/2/tags", {"tag": "early"}).status_code == 409, (
        "session 2 is not submitted"
    )
    db.expire_all()
    assert sorted((row.tag, row.note) for row in db.scalars(select(SubmissionTag))) == [
        ("symmetry", "mirrors left and right"),
        ("transitional", None),
    ]
    exported = bot.client.get(f"/researcher/studies/{STUDY}/submissions.csv")
    (row,) = csv.DictReader(io.StringIO(exported.text))
    assert (row["participant"], row["session"], row["tags"]) == (
        expert.pseudonym,
        "1",
        "symmetry;transitional",
    )
    assert row["automatic"] == "True" and float(row["span_minutes"]) >= 0
    bot.submit(tags, {"remove": "symmetry"})
    db.expire_all()
    assert [row.tag for row in db.scalars(select(SubmissionTag))] == ["transitional"]
    actions = db.scalars(
        select(AuditEvent.action).where(AuditEvent.action.in_(("tag", "untag"))).order_by(AuditEvent.id)
    ).all()
    assert actions == ["tag", "tag", "tag", "untag"]


def test_the_participant_page_shows_page_timings_and_development_time(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, STUDY))[0]
    participant = Bot(app)
    participant.through_intake(f"/join/{enrolled.token}")
    participant.submit("/s/tutorial", {})
    assert participant.path == "/s/editor"
    bot, _ = opened(app, db, enrolled.participant)
    text = bot.page.text  # type: ignore[union-attr]
    assert "Development time: <strong>" in text and "min</strong> active" in text
    assert "Page timings outside the sessions" in text
    assert "<td>consent</td>" in text and "<td>demographics</td>" in text and "<td>order</td>" in text
    assert "<td>tutorial</td>" in text and "<td>editor</td>" in text

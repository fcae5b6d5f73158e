"""The participant's pages over HTTP: the server decides the page, answers are checked, nothing is lost."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator
from datetime import timedelta
from pathlib import Path

import pytest
from fastapi import FastAPI
from hypothesis import given
from hypothesis import strategies as st
from sqlalchemy import Engine, select
from sqlalchemy.orm import Session

from app.core.db import make_session_factory, utcnow
from app.core.security import code_digest
from app.main import sweep_deadlines
from app.models import (
    AuditEvent,
    CodeSnapshot,
    Consent,
    Demographics,
    LikertAnswer,
    PageEvent,
    Participant,
    Run,
    StudySession,
    Submission,
    TlxResponse,
)
from app.participation import flow
from app.participation.service import Enrolment, withdraw
from app.studies.schemas import STUDIES_DIR
from app.studies.service import load_study
from tests.fixtures.runs import worker_beating
from tests.fixtures.web import Bot, enrol_committed, load_bundled, make_app, private_broker, web_settings

pytestmark = pytest.mark.db


@pytest.fixture
def app(engine: Engine, db: Session, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[FastAPI]:
    """The web app on the test database (emptied after each test by the db fixture); queued runs
    go to an embedded broker in the test's folder, where no worker takes them (one seems to beat)."""
    worker_beating(db)
    with private_broker(tmp_path, monkeypatch):
        yield make_app(web_settings(str(tmp_path), RUNS_PER_MINUTE="3"), make_session_factory(engine))


def link(token: str) -> str:
    """A personal link's path."""
    return f"/join/{token}"


def fresh(db: Session, participant: Participant) -> Participant:
    """The participant as stored now."""
    db.expire_all()
    return db.get_one(Participant, participant.id)


def test_any_page_but_the_current_redirects_there(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.open(link(enrolled.token))
    assert bot.path == "/s/consent"
    for elsewhere in ("/s/editor", "/s/tlx", "/s/done", "/", "/s/"):
        bot.open(elsewhere)
        assert bot.path == "/s/consent"
    assert bot.open("/s/nonsense").url.path == "/s/consent"


def test_pages_need_a_participant(app: FastAPI) -> None:
    bot = Bot(app)
    assert bot.open("/s/editor").url.path == "/join"
    assert bot.api("POST", "/api/editor/save", {"source": "x", "seq": 1}).status_code in (401, 403)
    assert bot.open("/join/not-a-token").status_code == 404


def test_consent_then_demographics_keep_answers_on_errors(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.open(link(enrolled.token))
    refused = bot.submit("/s/consent", {})
    assert refused.status_code == 400 and "tick the box" in refused.text
    assert bot.path == "/s/consent"
    bot.submit("/s/consent", {"agree": "yes"})
    assert bot.path == "/s/demographics"
    wrong = bot.submit("/s/demographics", {"age": "7", "major": "Physics", "gender": "robot"})
    assert wrong.status_code == 400
    assert "whole years" in wrong.text and "Choose one of the options" in wrong.text
    assert 'value="Physics"' in wrong.text, "the answers typed so far are kept"
    bot.submit("/s/demographics", {"age": "31", "major": "Physics", "degree": "doctorate"})
    assert bot.path == "/s/tutorial"
    consent = db.scalar(select(Consent).where(Consent.participant_id == enrolled.participant.id))
    assert consent is not None and consent.version == "demo-1" and len(consent.text_sha256) == 64
    answers = db.scalar(select(Demographics).where(Demographics.participant_id == enrolled.participant.id))
    assert answers is not None
    assert (answers.age, answers.major, answers.degree, answers.gender, answers.rl_experience) == (
        31,
        "Physics",
        "doctorate",
        None,
        None,
    )


def test_join_by_code_however_typed(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.open("/join")
    typed = enrolled.code.lower().replace("-", " ")
    bot.submit("/join", {"code": typed})
    assert bot.path == "/s/consent"
    assert enrolled.code in bot.page.text, "the consent page shows the code to keep"  # type: ignore[union-attr]
    wrong = Bot(app)
    wrong.open("/join")
    assert wrong.submit("/join", {"code": "ZZZZ-ZZZZ"}).status_code == 400


def test_the_database_holds_no_participant_code_and_a_link_shows_its_code(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    stored = db.execute(select(Participant.__table__)).mappings().one()
    normalised = enrolled.code.replace("-", "")
    assert not any(normalised in str(value) or enrolled.code in str(value) for value in stored.values())
    assert stored["code_digest"] == code_digest(enrolled.code)
    bot = Bot(app)
    bot.open(link(enrolled.token))
    assert enrolled.code in bot.page.text  # type: ignore[union-attr]


def test_forms_and_api_calls_need_the_csrf_token(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.open(link(enrolled.token))
    assert bot.submit("/s/consent", {"agree": "yes"}, csrf="forged").status_code == 403
    assert bot.client.post("/s/consent", data={"agree": "yes"}).status_code == 403
    assert fresh(db, enrolled.participant).page == "consent"
    bot.through_intake(link(enrolled.token))
    bot.submit("/s/tutorial")
    for csrf in ("", "forged"):
        refused = bot.api("POST", "/api/editor/save", {"source": "x = 1", "seq": 5}, csrf=csrf)
        assert refused.status_code == 403
    assert db.scalar(select(CodeSnapshot.id)) is None


def test_editor_autosave_survives_refresh_and_ignores_late_saves(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.through_intake(link(enrolled.token))
    assert "<svg" in bot.page.text if bot.page else False, "the tutorial shows pictures"
    bot.submit("/s/tutorial")
    assert bot.path == "/s/editor"
    start = bot.editor_data()
    assert "def " in start["source"] and start["seq"] == 0 and start["deadline"]
    assert start["baseline"]["games"], "the baseline curve is on the page"
    assert bot.api("POST", "/api/editor/save", {"source": "# second\n", "seq": 2}).json()["seq"] == 2
    late = bot.api("POST", "/api/editor/save", {"source": "# first\n", "seq": 1})
    assert late.status_code == 200 and late.json()["seq"] == 2
    bot.open("/s/editor")
    again = bot.editor_data()
    assert again["source"] == "# second\n" and again["seq"] == 2
    assert again["deadline"] == start["deadline"], "the clock does not restart on refresh"
    other_machine = Bot(app)
    other_machine.open(link(enrolled.token))
    assert other_machine.path == "/s/editor"
    assert other_machine.editor_data()["source"] == "# second\n"


def test_code_over_the_cap_is_refused_and_nothing_is_lost(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.through_intake(link(enrolled.token))
    bot.submit("/s/tutorial")
    bot.api("POST", "/api/editor/save", {"source": "kept = 1\n", "seq": 1})
    huge = "x = 1\n" * 20_000
    refused = bot.api("POST", "/api/editor/save", {"source": huge, "seq": 2})
    assert refused.status_code == 413 and "limit" in refused.json()["detail"]
    assert bot.api("POST", "/api/editor/run", {"source": huge, "seq": 3}).status_code == 413
    bot.open("/s/editor")
    assert bot.editor_data()["source"] == "kept = 1\n"


def test_static_errors_come_back_with_their_line_and_start_no_run(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.through_intake(link(enrolled.token))
    bot.submit("/s/tutorial")
    broken = "def similar(state, action):\n    return [\n\nx = (\n"
    answer = bot.api("POST", "/api/editor/run", {"source": broken, "seq": 1}).json()
    assert answer["run_id"] is None and answer["error"]["kind"] == "syntax"
    assert isinstance(answer["error"]["line"], int)
    missing = bot.api("POST", "/api/editor/check", {"source": "def other(state):\n    return 1\n"}).json()
    assert missing["ok"] is False and missing["error"]["kind"] == "missing"
    assert db.scalar(select(Run.id)) is None
    snapshot = db.scalar(select(CodeSnapshot).order_by(CodeSnapshot.id.desc()))
    assert snapshot is not None and snapshot.source == broken and snapshot.reason == "run"


def test_runs_are_rate_limited_and_a_new_run_cancels_the_last(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.through_intake(link(enrolled.token))
    bot.submit("/s/tutorial")
    source = bot.editor_data()["source"]
    ids = [
        bot.api("POST", "/api/editor/run", {"source": source, "seq": n}).json()["run_id"] for n in (1, 2, 3)
    ]
    assert all(isinstance(run_id, int) for run_id in ids)
    limited = bot.api("POST", "/api/editor/run", {"source": source, "seq": 4})
    assert limited.status_code == 429 and limited.json()["retry_after"] >= 1
    assert "wait" in limited.json()["detail"]
    db.expire_all()
    flags = [db.get_one(Run, run_id).cancel_requested for run_id in ids]
    assert flags == [True, True, False]
    run = db.get_one(Run, ids[-1])
    assert run.request["replay"] is True and run.source == source and run.procedure == "test"


def test_one_participant_cannot_reach_anothers_runs(app: FastAPI, db: Session) -> None:
    first, second = enrol_committed(db, load_bundled(db, "demo"), 2)
    alice, bob = Bot(app), Bot(app)
    for bot, enrolled in ((alice, first), (bob, second)):
        bot.through_intake(link(enrolled.token))
        bot.submit("/s/tutorial")
    source = alice.editor_data()["source"]
    run_id = alice.api("POST", "/api/editor/run", {"source": source, "seq": 1}).json()["run_id"]
    for method, path in (
        ("GET", f"/api/runs/{run_id}/events"),
        ("GET", f"/api/runs/{run_id}/replay"),
        ("POST", f"/api/runs/{run_id}/cancel"),
    ):
        assert bob.api(method, path).status_code == 404
    assert bob.editor_data()["runs"] == [] and bob.editor_data()["active_run"] is None
    db.expire_all()
    assert db.get_one(Run, run_id).cancel_requested is False
    assert alice.api("POST", f"/api/runs/{run_id}/cancel").json()["status"] == "cancelling"


def test_the_deadline_submits_the_last_saved_code_with_the_browser_gone(
    app: FastAPI, db: Session, engine: Engine
) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.through_intake(link(enrolled.token))
    bot.submit("/s/tutorial")
    bot.api("POST", "/api/editor/save", {"source": "last = 'saved'\n", "seq": 7})
    session = db.scalar(select(StudySession).where(StudySession.participant_id == enrolled.participant.id))
    assert session is not None
    session.deadline_at = utcnow() - timedelta(seconds=30)
    db.commit()
    assert sweep_deadlines(make_session_factory(engine)) == [session.id]
    submission = db.scalar(select(Submission).where(Submission.session_id == session.id))
    assert submission is not None and submission.automatic and submission.source == "last = 'saved'\n"
    assert fresh(db, enrolled.participant).page == "tlx"
    assert db.scalar(select(AuditEvent.action).where(AuditEvent.session_id == session.id)) == "auto_submit"
    late = bot.api("POST", "/api/editor/save", {"source": "too late", "seq": 8})
    assert late.status_code == 409 and late.json()["redirect"] == "/s/tlx"
    assert bot.open("/s/editor").url.path == "/s/tlx"
    assert sweep_deadlines(make_session_factory(engine)) == [], "a session is submitted once"


def test_questionnaires_store_blanks_as_null_then_the_next_session_opens(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.through_intake(link(enrolled.token))
    bot.submit("/s/tutorial")
    source = bot.editor_data()["source"]
    assert bot.api("POST", "/api/editor/submit", {"source": source, "seq": 1}).json()["redirect"] == "/s/tlx"
    bot.open("/s/")
    assert bot.path == "/s/tlx"
    assert bot.submit("/s/tlx", {"tlx_mental": "7"}).status_code == 400, "off the 21 ticks"
    bot.submit("/s/tlx", {"tlx_mental": "55", "tlx_effort": "100"})
    assert bot.path == "/s/likert"
    tlx = db.scalar(select(TlxResponse))
    assert tlx is not None and (tlx.mental, tlx.effort, tlx.physical) == (55, 100, None)
    assert tlx.raw_score is None, "the raw score needs all six"
    bot.submit("/s/likert", {})
    answers = db.scalars(select(LikertAnswer)).all()
    assert answers and all(answer.raw_value is None for answer in answers)
    assert bot.path == "/s/tutorial", "the demo's second session opens at once"
    participant = fresh(db, enrolled.participant)
    assert participant.session_number == 2
    events = db.scalars(
        select(PageEvent).where(PageEvent.participant_id == participant.id).order_by(PageEvent.id)
    ).all()
    assert [e.page for e in events][:6] == ["consent", "demographics", "tutorial", "editor", "tlx", "likert"]
    assert all(e.submitted_at is not None and e.submitted_at >= e.entered_at for e in events[:6])


def test_the_next_session_waits_for_the_studys_spacing(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "exp2-pursuit"))[0]
    bot = Bot(app)
    bot.through_intake(link(enrolled.token))
    bot.submit("/s/tutorial")
    bot.api("POST", "/api/editor/submit", {"source": bot.editor_data()["source"], "seq": 1})
    bot.open("/s/tlx")
    bot.submit("/s/tlx", {})
    if bot.path == "/s/likert":
        bot.submit("/s/likert", {})
    assert bot.path == "/s/wait"
    session = db.scalar(
        select(StudySession).where(
            StudySession.participant_id == enrolled.participant.id, StudySession.number == 2
        )
    )
    assert session is not None and session.opens_at is not None
    assert timedelta(days=6.99) < session.opens_at - utcnow() <= timedelta(days=7)
    assert bot.open("/s/tutorial").url.path == "/s/wait"
    session.opens_at = utcnow() - timedelta(minutes=1)
    db.commit()
    assert bot.open("/s/").url.path == "/s/tutorial"


def test_24_participants_of_experiment_2_get_every_order_equally_often(db: Session) -> None:
    version = load_bundled(db, "exp2-pursuit")
    enrolled = enrol_committed(db, version, 24)
    orders = Counter(tuple(e.participant.condition_order) for e in enrolled)
    assert len(orders) == 6 and set(orders.values()) == {4}
    assert len({e.code for e in enrolled}) == len({e.participant.code_digest for e in enrolled}) == 24


def test_a_withdrawn_participants_order_is_given_to_the_next(db: Session) -> None:
    version = load_bundled(db, "exp2-pursuit")
    enrolled = enrol_committed(db, version, 12)  # each group's six orders, once each
    leaving = enrolled[2].participant
    withdraw(db, leaving, actor="cli", reason="asked to stop")
    db.commit()
    replacement = enrol_committed(db, version, 1)[0].participant
    assert replacement.group_key == leaving.group_key, "the group one short"
    assert replacement.condition_order == leaving.condition_order


@given(st.lists(st.sampled_from("ABCDEF"), min_size=2, max_size=6, unique=True))
def test_latin_square_orders_balance_positions(conditions: list[str]) -> None:
    rows = flow.condition_orders(conditions, "latin_square")
    for position in range(len(conditions)):
        counts = Counter(row[position] for row in rows)
        assert set(counts) == set(conditions) and len(set(counts.values())) == 1
    if len(conditions) % 2 == 0:
        pairs = Counter((row[i], row[i + 1]) for row in rows for i in range(len(row) - 1))
        assert len(pairs) == len(conditions) * (len(conditions) - 1) and set(pairs.values()) == {1}


def demo_text(change: Callable[[str], str]) -> str:
    """The demo study's file, changed."""
    return change((STUDIES_DIR / "demo.toml").read_text(encoding="utf-8"))


def enrolled_in(db: Session, text: str) -> Enrolment:
    """A participant enrolled in the study of this file."""
    version = load_study(db, text)
    db.commit()
    return enrol_committed(db, version)[0]


def submit_the_editor(bot: Bot) -> str:
    """From the tutorial, open the editor and submit its code; where the server sends the browser."""
    bot.submit("/s/tutorial")
    source = bot.editor_data()["source"]
    redirect: str = bot.api("POST", "/api/editor/submit", {"source": source, "seq": 1}).json()["redirect"]
    bot.open(redirect)
    return redirect


def finish_a_demo_session(bot: Bot) -> None:
    """Tutorial, editor, TLX and Likert items, every answer left blank."""
    assert submit_the_editor(bot) == "/s/tlx"
    bot.submit("/s/tlx", {})
    bot.submit("/s/likert", {})


def test_a_study_without_the_tlx_goes_from_the_editor_to_the_likert_page(app: FastAPI, db: Session) -> None:
    enrolled = enrolled_in(db, demo_text(lambda text: text.replace("[tlx]\n", "[tlx]\nenabled = false\n")))
    bot = Bot(app)
    bot.through_intake(link(enrolled.token))
    assert submit_the_editor(bot) == "/s/likert"
    assert bot.open("/s/tlx").url.path == "/s/likert"
    bot.submit("/s/likert", {})
    assert bot.path == "/s/tutorial", "the second session follows"
    assert db.scalar(select(TlxResponse.id)) is None
    assert db.scalar(select(PageEvent.id).where(PageEvent.page == "tlx")) is None


def test_experiment_3s_experts_go_from_the_editor_to_their_next_session(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "exp3-experts"))[0]
    bot = Bot(app)
    bot.through_intake(link(enrolled.token))
    assert submit_the_editor(bot) == "/s/wait"
    assert bot.path == "/s/tutorial", "the next session opens at once"
    assert fresh(db, enrolled.participant).session_number == 2
    assert db.scalar(select(TlxResponse.id)) is None


def test_the_debrief_comes_once_after_the_last_session_then_the_end(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.through_intake(link(enrolled.token))
    finish_a_demo_session(bot)
    assert bot.path == "/s/tutorial"
    finish_a_demo_session(bot)
    assert bot.path == "/s/debrief"
    assert "What the demo was about" in bot.page.text if bot.page else False
    assert bot.open("/s/").url.path == "/s/debrief", "a reload stays on the debrief"
    bot.submit("/s/debrief")
    assert bot.path == "/s/done"
    assert bot.open("/s/debrief").url.path == "/s/done"
    visits = db.scalars(select(PageEvent).where(PageEvent.page == "debrief")).all()
    assert [(visit.session_id, visit.submitted_at is not None) for visit in visits] == [(None, True)]
    statuses = db.scalars(
        select(StudySession.status).where(StudySession.participant_id == enrolled.participant.id)
    ).all()
    assert statuses == ["done", "done"]


def test_without_a_debrief_text_the_last_session_ends_on_the_thank_you_page(
    app: FastAPI, db: Session
) -> None:
    enrolled = enrolled_in(db, demo_text(lambda text: text.split("\n[debrief]")[0]))
    bot = Bot(app)
    bot.through_intake(link(enrolled.token))
    finish_a_demo_session(bot)
    finish_a_demo_session(bot)
    assert bot.path == "/s/done"
    assert bot.open("/s/debrief").url.path == "/s/done"

"""A participant bot walks Experiment 2's three sessions over HTTP, with a real worker running its code."""

from __future__ import annotations

import math
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import pytest
from sqlalchemy import select

from app.core.db import utcnow
from app.main import sweep_deadlines
from app.models import StudySession, Submission, TlxResponse
from tests.fixtures.cluster import Cluster, cluster
from tests.fixtures.submissions import good_pursuit_source, open_next_session
from tests.fixtures.web import Bot, enrol_committed, load_bundled, make_app, web_settings

pytestmark = [pytest.mark.integration, pytest.mark.db, pytest.mark.sandbox]
FAILS_AT_LINE_3 = "def {name}(*args):\n    values = [1, 2]\n    return values[5]\n"
FUNCTIONS = {
    "QA": "abstract(state)",
    "QR": "shaping(state, action, next_state)",
    "QS": "similar(state, action)",
}


@pytest.fixture
def group(tmp_path: Path, database_url: str, monkeypatch: pytest.MonkeyPatch) -> Iterator[Cluster]:
    """A real worker on the embedded broker and the test's database."""
    with cluster(tmp_path, database_url, None, monkeypatch) as running:
        running.start_worker(concurrency=1)
        yield running


def failing_source(condition: str) -> str:
    """A file with the right function that raises at line 3."""
    name = FUNCTIONS[condition].split("(")[0]
    return FAILS_AT_LINE_3.format(name=name)


def finish_questionnaires(bot: Bot, answers: dict[str, str]) -> None:
    """TLX, then the Likert items."""
    assert bot.path == "/s/tlx", bot.path
    bot.submit("/s/tlx", answers)
    assert bot.path == "/s/likert"
    bot.submit("/s/likert", {"likert_difficulty": "4"} if "likert_difficulty" in bot.page.text else {})  # type: ignore[union-attr]


def test_a_participant_walks_three_sessions(group: Cluster, tmp_path: Path) -> None:
    app = make_app(web_settings(str(tmp_path / "web")), group.sessions)
    with group.sessions() as db:
        # Twelve enrolments: six in each group, with the six orders; the good run is a quick
        # Pursuit QR agent.
        cohort = enrol_committed(db, load_bundled(db, "exp2-pursuit"), 12)
        enrolled = next(
            e
            for e in cohort
            if e.participant.group_key == "pursuit" and e.participant.condition_order[0] == "QR"
        )
    participant_id = enrolled.participant.id
    order = enrolled.participant.condition_order
    bot = Bot(app)
    bot.through_intake(f"/join/{enrolled.token}")

    # Session 1: a refresh mid-editor, a syntax error, a failing run, a good run, then submit.
    bot.submit("/s/tutorial")
    data = bot.editor_data()
    assert data["session"]["condition"] == order[0] and data["lower_is_better"] is True
    good = good_pursuit_source(order[0])
    assert bot.api("POST", "/api/editor/save", {"source": good, "seq": 1}).status_code == 200
    bot.open("/s/editor")
    assert bot.path == "/s/editor" and bot.editor_data()["source"] == good
    syntax = bot.api("POST", "/api/editor/run", {"source": good + "\ndef broken(:\n", "seq": 2}).json()
    assert syntax["run_id"] is None and syntax["error"]["kind"] == "syntax"
    assert syntax["error"]["line"] == good.count("\n") + 2
    failing = bot.api("POST", "/api/editor/run", {"source": failing_source(order[0]), "seq": 3}).json()
    end = bot.run_events(failing["run_id"])[-1][1]
    assert end["status"] == "failed" and end["error"]["kind"] == "exception" and end["error"]["line"] == 3
    run_id = bot.api("POST", "/api/editor/run", {"source": good, "seq": 4}).json()["run_id"]
    received = bot.run_events(run_id)
    points = [data for name, data in received if name == "batch"]
    assert [p["games"] for p in points] == list(range(100, 100_001, 100))
    assert all(math.isfinite(p["score"]) and p["score"] >= 1 for p in points)
    assert received[-1][0] == "end" and received[-1][1]["status"] == "succeeded"
    assert received[-1][1]["replay"] is True
    game = bot.api("GET", f"/api/runs/{run_id}/replay").json()
    assert game["domain"] == "pursuit-v1" and game["frames"]
    bot.open("/s/editor")
    assert [run["status"] for run in bot.editor_data()["runs"]] == ["failed", "succeeded"]
    assert bot.api("POST", "/api/editor/submit", {"source": good, "seq": 5}).json()["redirect"] == "/s/tlx"
    bot.open("/s/")
    finish_questionnaires(
        bot,
        {
            f"tlx_{key}": "50"
            for key in ("mental", "physical", "temporal", "performance", "effort", "frustration")
        },
    )
    assert bot.path == "/s/wait"
    assert bot.open("/s/editor").url.path == "/s/wait", "the gate holds"

    # Session 2: the browser goes away; the deadline submits the last saved code.
    open_next_session(group.sessions, participant_id, 2)
    assert bot.open("/s/").url.path == "/s/tutorial"
    bot.submit("/s/tutorial")
    assert bot.editor_data()["session"]["condition"] == order[1]
    bot.api("POST", "/api/editor/save", {"source": "# unfinished\n", "seq": 1})
    with group.sessions() as db, db.begin():
        session = db.scalar(
            select(StudySession).where(
                StudySession.participant_id == participant_id, StudySession.number == 2
            )
        )
        assert session is not None
        session.deadline_at = utcnow() - timedelta(minutes=1)
    assert len(sweep_deadlines(group.sessions)) == 1
    bot.open("/s/")
    finish_questionnaires(bot, {})

    # Session 3, then the end of the study.
    open_next_session(group.sessions, participant_id, 3)
    bot.open("/s/")
    bot.submit("/s/tutorial")
    assert bot.editor_data()["session"]["condition"] == order[2]
    bot.api("POST", "/api/editor/submit", {"source": "# last\n", "seq": 1})
    bot.open("/s/")
    finish_questionnaires(bot, {"tlx_mental": "100"})
    assert bot.path == "/s/done"
    assert bot.open("/s/editor").url.path == "/s/done"

    with group.sessions() as db:
        submissions = db.scalars(
            select(Submission)
            .join(StudySession)
            .where(StudySession.participant_id == participant_id)
            .order_by(StudySession.number)
        ).all()
        assert [(s.automatic, s.source) for s in submissions] == [
            (False, good),
            (True, "# unfinished\n"),
            (False, "# last\n"),
        ]
        ratings = db.scalars(select(TlxResponse.mental).order_by(TlxResponse.id)).all()
        assert ratings == [50, None, 100]

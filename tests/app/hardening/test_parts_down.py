"""With no worker or no broker, the participant is told within seconds and no run is left queued."""

from __future__ import annotations

from datetime import timedelta

import pytest
from fastapi import FastAPI
from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from app.core.config import get_settings
from app.core.db import utcnow
from app.jobs import sender
from app.main import sweep_deadlines
from app.models import Run, RunStatus, WorkerHeartbeat
from app.runs.service import NO_WORKER, beat, forget_worker, workers_alive
from tests.app.hardening.conftest import in_editor, with_worker
from tests.fixtures.web import Bot

pytestmark = pytest.mark.db


def start_run(bot: Bot) -> tuple[int, dict[str, object]]:
    """Ask for a test run of the page's code; the status and the answer."""
    source = bot.editor_data()["source"]
    answer = bot.api("POST", "/api/editor/run", {"source": source, "seq": 1})
    return answer.status_code, answer.json()


def test_with_no_worker_a_run_is_refused_at_once_with_a_message_and_none_is_queued(
    app: FastAPI, db: Session, caplog: pytest.LogCaptureFixture
) -> None:
    bot, _ = in_editor(app, db)
    status, answer = start_run(bot)
    assert status == 200 and answer["run_id"] is None
    error = answer["error"]
    assert isinstance(error, dict) and error["kind"] == "unavailable"
    assert "No worker is running" in error["message"] and "researcher has been notified" in error["message"]
    assert db.scalar(select(func.count(Run.id))) == 0
    assert any("no worker has been seen" in record.message for record in caplog.records), "logged"


def test_a_worker_that_stopped_long_ago_counts_as_none(app: FastAPI, db: Session) -> None:
    db.add(WorkerHeartbeat(name="gone:1", seen_at=utcnow() - timedelta(minutes=5)))
    db.commit()
    bot, _ = in_editor(app, db)
    assert start_run(bot)[1]["run_id"] is None
    assert not workers_alive(db, 20)


def test_queued_runs_fail_with_a_message_once_every_worker_is_gone(app: FastAPI, db: Session) -> None:
    with_worker(db)
    bot, _ = in_editor(app, db)
    status, answer = start_run(bot)
    run_id = answer["run_id"]
    assert status == 200 and isinstance(run_id, int)
    sweep_deadlines(app.state.sessions, 20)
    db.expire_all()
    assert db.get_one(Run, run_id).status == RunStatus.QUEUED, "a live worker will take it"
    long_ago = utcnow() - timedelta(seconds=60)
    db.execute(update(WorkerHeartbeat).values(seen_at=long_ago))
    db.execute(update(Run).where(Run.id == run_id).values(queued_at=long_ago))
    db.commit()
    sweep_deadlines(app.state.sessions, 20)
    db.expire_all()
    run = db.get_one(Run, run_id)
    assert run.status == RunStatus.FAILED and run.error_message == NO_WORKER
    stream = bot.client.get(f"/api/runs/{run_id}/events").text
    assert "event: end" in stream and NO_WORKER in stream, "the page's live curve says why"


def test_with_the_broker_unreachable_starting_a_run_says_so_and_leaves_no_queued_run(
    app: FastAPI, db: Session, monkeypatch: pytest.MonkeyPatch
) -> None:
    with_worker(db)
    bot, _ = in_editor(app, db)
    monkeypatch.setenv("REDIS_URL", "redis://127.0.0.1:1/0")  # nothing listens on port 1
    get_settings.cache_clear()
    sender.cache_clear()
    try:
        status, answer = start_run(bot)
    finally:
        monkeypatch.delenv("REDIS_URL")
        get_settings.cache_clear()
        sender.cache_clear()
    assert status == 503 and "could not be queued" in str(answer["detail"])
    db.expire_all()
    runs = db.scalars(select(Run)).all()
    assert [run.status for run in runs] == [RunStatus.FAILED], "no orphan left queued"
    assert runs[0].error_message == "the run could not be queued; try again"
    assert bot.editor_data() if bot.open("/s/editor") else False, "the code was saved all the same"


def test_a_worker_beats_and_its_heartbeat_goes_when_it_stops(db: Session) -> None:
    assert not workers_alive(db, 20)
    beat(db, "host:7")
    beat(db, "host:7")
    db.commit()
    assert workers_alive(db, 20)
    assert db.scalar(select(func.count()).select_from(WorkerHeartbeat)) == 1
    forget_worker(db, "host:7")
    db.commit()
    assert not workers_alive(db, 20)


def test_the_researchers_overview_says_when_no_worker_is_running(app: FastAPI, db: Session) -> None:
    from app.researchers.service import create_researcher

    create_researcher(db, "ada", "a long password")
    db.commit()
    researcher = Bot(app)
    researcher.open("/researcher/login")
    page = researcher.submit("/researcher/login", {"username": "ada", "password": "a long password"})
    assert "No worker is running" in page.text
    with_worker(db)
    assert "Workers: running" in researcher.open("/researcher").text

"""The live curve's event stream: every stored point once, in order, then the end; a reconnect resumes."""

from __future__ import annotations

import json
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
from fastapi import FastAPI
from sqlalchemy import Engine, select
from sqlalchemy.orm import Session

from app.core.db import make_session_factory, utcnow
from app.models import Run, RunBatch, RunStatus, StudySession
from app.rl.limits import limits_for
from app.rl.runs import RunRequest
from app.runs.service import create_test_run
from tests.fixtures.web import Bot, enrol_committed, load_bundled, make_app, private_broker, web_settings

pytestmark = pytest.mark.db


@pytest.fixture
def app(engine: Engine, db: Session, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[FastAPI]:
    """The app on the test database, its jobs kept in the test's folder."""
    with private_broker(tmp_path, monkeypatch):
        yield make_app(web_settings(str(tmp_path)), make_session_factory(engine))


def finished_run(db: Session, session_id: int, points: int) -> Run:
    """A test run of the session that stored ``points`` points and succeeded."""
    run = create_test_run(
        db, RunRequest("soccer-v1", "Q"), limits_for("soccer-v1", "test").as_dict(), session_id=session_id
    )
    start = utcnow()
    for index in range(points):
        db.add(
            RunBatch(
                run_id=run.id,
                repetition=0,
                index=index,
                games=50 * (index + 1),
                score=index / 100,
                emitted_at=start + timedelta(milliseconds=index),
            )
        )
    run.status = RunStatus.SUCCEEDED.value
    run.average = 0.1
    db.commit()
    return run


def events(bot: Bot, run_id: int, last_id: int | None = None) -> list[tuple[str, dict[str, Any], str]]:
    """Every event of the stream: (name, data, id)."""
    headers = {"Last-Event-ID": str(last_id)} if last_id is not None else {}
    received = []
    with bot.client.stream("GET", f"/api/runs/{run_id}/events", headers=headers) as response:
        name, event_id = "", ""
        for line in response.iter_lines():
            if line.startswith("id: "):
                event_id = line[4:]
            elif line.startswith("event: "):
                name = line[7:]
            elif line.startswith("data: "):
                received.append((name, json.loads(line[6:]), event_id))
    return received


def participant_in_editor(app: FastAPI, db: Session) -> tuple[Bot, int]:
    """A demo participant in their first session's editor, and that session's id."""
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.through_intake(f"/join/{enrolled.token}")
    bot.submit("/s/tutorial")
    session_id = db.scalar(
        select(StudySession.id).where(
            StudySession.participant_id == enrolled.participant.id, StudySession.number == 1
        )
    )
    assert session_id is not None
    return bot, session_id


def test_a_finished_runs_stream_sends_every_point_then_ends(app: FastAPI, db: Session) -> None:
    bot, session_id = participant_in_editor(app, db)
    run = finished_run(db, session_id, 20)
    received = events(bot, run.id)
    batches = [data for name, data, _ in received if name == "batch"]
    assert [b["index"] for b in batches] == list(range(20))
    assert [b["games"] for b in batches] == [50 * (i + 1) for i in range(20)]
    assert received[-1][0] == "end" and received[-1][1]["status"] == "succeeded"
    assert received[-1][1]["average"] == 0.1 and received[-1][1]["error"] is None


def test_a_reconnect_resumes_after_the_last_point_it_had(app: FastAPI, db: Session) -> None:
    bot, session_id = participant_in_editor(app, db)
    run = finished_run(db, session_id, 12)
    first = events(bot, run.id)
    ids = [int(event_id) for name, _, event_id in first if name == "batch"]
    resumed = events(bot, run.id, last_id=ids[4])
    assert [data["index"] for name, data, _ in resumed if name == "batch"] == list(range(5, 12))
    assert resumed[-1][0] == "end"


def test_a_stream_longer_than_one_poll_arrives_whole(app: FastAPI, db: Session) -> None:
    bot, session_id = participant_in_editor(app, db)
    run = finished_run(db, session_id, 1200)
    batches = [data["index"] for name, data, _ in events(bot, run.id) if name == "batch"]
    assert batches == list(range(1200))

"""The live monitor: each participant's status derived from what happened, their clock, runs,
latest run's curve and error; the worker side; filters and pages; its JSON refresh."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi import FastAPI
from hypothesis import given
from hypothesis import strategies as st
from sqlalchemy import Engine, select
from sqlalchemy.orm import Session

from app.core.db import make_session_factory, utcnow
from app.editor.service import start_editing
from app.models import Participant, RunStatus, StudySession
from app.monitor.service import SPARK_POINTS, thinned
from app.participants.service import delete_on_request
from app.participation.service import withdraw
from tests.fixtures.runs import make_batch, make_run, worker_beating
from tests.fixtures.web import enrol_committed, load_bundled, make_app, new_researcher, web_settings

pytestmark = pytest.mark.db


@pytest.fixture
def app(engine: Engine, tmp_path: Path) -> FastAPI:
    return make_app(web_settings(str(tmp_path)), make_session_factory(engine))


def first_session(db: Session, participant: Participant) -> StudySession:
    session = db.scalars(select(StudySession).where(StudySession.participant_id == participant.id)).first()
    assert session is not None
    return session


@pytest.fixture
def room(db: Session) -> dict[str, Participant]:
    """Demo participants in each state the monitor tells apart."""
    people = [e.participant for e in enrol_committed(db, load_bundled(db, "demo"), 9)]
    names = [
        "new",
        "consented",
        "editing",
        "paused",
        "answering",
        "timed out",
        "done",
        "withdrawn",
        "deleted",
    ]
    room = dict(zip(names, people, strict=True))
    room["consented"].page = "tutorial"
    for name in ("editing", "paused"):
        start_editing(first_session(db, room[name]))
        room[name].page = "editor"
    first_session(db, room["paused"]).paused_at = utcnow()
    room["answering"].page = "tlx"
    room["timed out"].page = "tlx"
    first_session(db, room["timed out"]).auto_submitted = True
    room["done"].page = "done"
    withdraw(db, room["withdrawn"], "test", "asked to stop")
    delete_on_request(db, room["deleted"], "test", "asked to delete")
    session = first_session(db, room["editing"])
    run = make_run(session_id=session.id, status=RunStatus.FAILED.value, error_kind="value")
    run.batches = [make_batch(index=i) for i in range(100)]
    db.add_all([run, make_run(session_id=session.id, status=RunStatus.QUEUED.value)])
    db.flush()
    db.add(make_run(session_id=session.id, status=RunStatus.SUCCEEDED.value))  # the newest
    worker_beating(db)
    db.commit()
    return room


def by_pseudonym(data: dict) -> dict[str, dict]:  # type: ignore[type-arg]
    return {row["pseudonym"]: row for row in data["rows"]}


def test_each_participant_has_the_status_that_what_happened_says(
    app: FastAPI, db: Session, room: dict[str, Participant]
) -> None:
    bot = new_researcher(app, db)
    data = bot.client.get("/researcher/studies/demo/monitor.json").json()
    rows = by_pseudonym(data)
    status = {name: rows[p.pseudonym]["status"] for name, p in room.items()}
    assert status == {
        "new": "not started",
        "consented": "consented",
        "editing": "editing",
        "paused": "editing",
        "answering": "answering",
        "timed out": "timed out",
        "done": "completed",
        "withdrawn": "withdrawn",
        "deleted": "deleted",
    }
    editing, paused = rows[room["editing"].pseudonym], rows[room["paused"].pseudonym]
    assert 0 < editing["remaining_seconds"] <= 600 and not editing["paused"]
    assert paused["paused"]
    assert editing["runs"] == 3
    assert editing["latest_run"]["status"] == "succeeded", "the newest run is the latest"
    assert rows[room["new"].pseudonym]["runs"] == 0 and rows[room["new"].pseudonym]["curve"] == []
    assert data["queue"] == {"queued": 1, "running": 0, "workers": 1, "stuck": 0, "failed_last_hour": 0}


def test_the_filter_pages_and_refusals(app: FastAPI, db: Session, room: dict[str, Participant]) -> None:
    bot = new_researcher(app, db)
    editing = bot.client.get("/researcher/studies/demo/monitor.json", params={"status": "editing"}).json()
    assert editing["total"] == 2 and {r["status"] for r in editing["rows"]} == {"editing"}
    asleep = bot.client.get("/researcher/studies/demo/monitor.json", params={"status": "asleep"})
    assert asleep.status_code == 400
    assert bot.client.get("/researcher/studies/nothing/monitor.json").status_code == 404
    page = bot.open("/researcher/studies/demo/monitor?status=withdrawn")
    assert page.status_code == 200 and 'id="monitor-data"' in page.text
    enrol_committed(db, load_bundled(db, "demo"), 100)
    second = bot.client.get("/researcher/studies/demo/monitor.json", params={"page": 2}).json()
    assert (second["total"], second["pages"], len(second["rows"])) == (109, 2, 9)


def test_the_latest_runs_curve_is_thinned_for_its_sparkline(
    app: FastAPI, db: Session, room: dict[str, Participant]
) -> None:
    session = first_session(db, room["done"])
    run = make_run(session_id=session.id, status=RunStatus.SUCCEEDED.value)
    run.batches = [make_batch(index=i) for i in range(100)]
    db.add(run)
    db.commit()
    rows = by_pseudonym(new_researcher(app, db).client.get("/researcher/studies/demo/monitor.json").json())
    curve = rows[room["done"].pseudonym]["curve"]
    assert len(curve) == SPARK_POINTS and curve[0] == 50.0 and curve[-1] == 50.0 - 99


@given(st.lists(st.floats(-1e6, 1e6), max_size=300))
def test_thinning_keeps_at_most_the_sparks_points_the_first_and_the_last(scores: list[float]) -> None:
    kept = thinned(scores)
    assert len(kept) == min(len(scores), SPARK_POINTS)
    if scores:
        assert kept[0] == round(scores[0], 4) and kept[-1] == round(scores[-1], 4)

"""The live monitor with a full study: its first paint and each refresh, on SQLite or PostgreSQL.

    python -m benchmarks.monitor [--participants 500] [--database-url URL] [--requests 20]

Makes a fresh database (an SQLite file, or a new database on the given PostgreSQL server,
dropped afterwards), loads the demo study, enrols the participants, gives every other one an
open session with three test runs of 100 points each, signs a researcher in, and times the
monitor's page (the first paint: the server draws the first hundred rows) and its JSON
refresh (what the page asks for every 2 s), each the median and maximum of ``--requests``
requests through the app in this process.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from fastapi.testclient import TestClient
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.config import Settings
from app.core.db import make_engine, make_session_factory, scratch_database, upgrade, utcnow
from app.editor.service import start_editing
from app.main import create_app
from app.models import Role, Run, RunBatch, RunKind, RunStatus, StudySession
from app.participation.service import enrol
from app.researchers.service import create_researcher
from app.studies.schemas import STUDIES_DIR
from app.studies.service import load_study_path

PASSWORD = "a long password"


def fill(db: Session, participants: int) -> None:
    """The demo study with ``participants`` enrolled, every other one editing with three runs."""
    version = load_study_path(db, STUDIES_DIR / "demo.toml")
    enrolled = enrol(db, version, participants)
    now = utcnow()
    for entry in enrolled[::2]:
        session = db.scalars(
            select(StudySession).where(StudySession.participant_id == entry.participant.id)
        ).first()
        assert session is not None
        start_editing(session, now)
        for _ in range(3):
            run = Run(
                kind=RunKind.TEST.value,
                status=RunStatus.SUCCEEDED.value,
                session_id=session.id,
                domain="soccer-v1",
                condition=session.condition,
                procedure="test",
                seed=0,
                request={},
                engine_version="benchmark",
                limits={},
            )
            run.batches = [
                RunBatch(repetition=0, index=i, games=100 * (i + 1), score=0.5, emitted_at=now)
                for i in range(100)
            ]
            db.add(run)
    create_researcher(db, "bench", PASSWORD, Role.RESEARCHER)


def timed(client: TestClient, url: str, requests: int) -> dict[str, float]:
    """Median and maximum milliseconds of ``requests`` GETs of ``url``."""
    times = []
    for _ in range(requests):
        started = time.perf_counter()
        answer = client.get(url)
        times.append((time.perf_counter() - started) * 1000)
        answer.raise_for_status()
    return {"median_ms": round(statistics.median(times), 1), "max_ms": round(max(times), 1)}


def main() -> None:
    """Fill a scratch database, then time the page and the refresh."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--participants", type=int, default=500)
    parser.add_argument("--database-url", default=None)
    parser.add_argument("--requests", type=int, default=20)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder, scratch_database(args.database_url, Path(folder)) as url:
        upgrade(url)
        engine = make_engine(url)
        sessions = make_session_factory(engine)
        started = time.perf_counter()
        with sessions() as db, db.begin():
            fill(db, args.participants)
        filled = time.perf_counter() - started
        settings = Settings.model_validate(
            {"SASSLAB_DATA_DIR": folder, "SASSLAB_SECRET_KEY": "benchmark", "DATABASE_URL": url}
        )
        app = create_app(settings, sessions, scheduler=False)
        with TestClient(app) as client:
            login = client.get("/researcher/login").text
            token = login.split('name="csrf-token" content="', 1)[1].split('"', 1)[0]
            form = {"username": "bench", "password": PASSWORD, "csrf_token": token}
            client.post("/researcher/login", data=form)
            figures = {
                "database": engine.dialect.name,
                "participants": args.participants,
                "filled_seconds": round(filled, 1),
                "first_paint": timed(client, "/researcher/studies/demo/monitor", args.requests),
                "refresh": timed(client, "/researcher/studies/demo/monitor.json", args.requests),
                "refresh_editing_only": timed(
                    client, "/researcher/studies/demo/monitor.json?status=editing", args.requests
                ),
            }
        engine.dispose()
    print(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()

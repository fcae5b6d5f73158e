"""/healthz, the worker's heartbeat check, and `sasslab health` as container checks call it."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import pytest
import uvicorn
from click.testing import CliRunner
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from app.cli import main
from app.core.db import make_engine, make_session_factory, utcnow
from app.core.hostid import process_host, process_name
from app.health.service import host_worker_beats
from app.runs.service import beat
from tests.fixtures.web import make_app, web_settings

pytestmark = pytest.mark.db


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def test_healthz_answers_ok_while_the_database_does(tmp_path: Path, db: Session, engine) -> None:  # type: ignore[no-untyped-def]
    client = TestClient(make_app(web_settings(str(tmp_path)), make_session_factory(engine)))
    answer = client.get("/healthz")
    assert answer.status_code == 200 and answer.json() == {"status": "ok"}
    assert answer.headers["cache-control"] == "no-store"


def test_healthz_is_503_without_the_database(tmp_path: Path) -> None:
    unreachable = make_engine(f"postgresql+psycopg://nobody@127.0.0.1:{free_port()}/none")
    client = TestClient(make_app(web_settings(str(tmp_path)), make_session_factory(unreachable)))
    answer = client.get("/healthz")
    assert answer.status_code == 503 and answer.json() == {"status": "database unavailable"}


def test_a_worker_beats_on_its_own_host_only_while_fresh(db: Session) -> None:
    assert not host_worker_beats(db, 20)
    beat(db, f"another-host/1:{12345}")
    db.commit()
    assert not host_worker_beats(db, 20), "another host's worker does not count"
    beat(db, process_name(4242), now=utcnow() - timedelta(seconds=60))
    db.commit()
    assert not host_worker_beats(db, 20), "a heartbeat older than the silence bound does not count"
    beat(db, process_name(4242))
    db.commit()
    assert host_worker_beats(db, 20)


def test_the_host_names_the_pid_namespace_too() -> None:
    namespace = Path("/proc/self/ns/pid").stat().st_ino
    assert process_host() == f"{socket.gethostname()}/{namespace}"
    assert process_name(7) == f"{process_host()}:7"


@pytest.fixture
def served(tmp_path: Path, engine) -> Iterator[str]:  # type: ignore[no-untyped-def]
    """The app served by a real uvicorn on a free port; its /healthz URL."""
    port = free_port()
    app = make_app(web_settings(str(tmp_path)), make_session_factory(engine))
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 10
    while not server.started and time.monotonic() < deadline:
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}/healthz"
    server.should_exit = True
    thread.join(10)


def test_the_web_check_passes_on_a_served_app(served: str) -> None:
    result = CliRunner().invoke(main, ["health", "web", "--url", served])
    assert result.exit_code == 0, result.output
    assert "web: ok" in result.output


def test_the_web_check_fails_with_the_reason_when_nothing_answers() -> None:
    url = f"http://127.0.0.1:{free_port()}/healthz"
    result = CliRunner().invoke(main, ["health", "web", "--url", url])
    assert result.exit_code == 1
    assert url in result.output and "refused" in result.output.lower()


def test_the_worker_check_reads_this_hosts_heartbeat(db: Session, migrated_url: str, clean_settings) -> None:  # type: ignore[no-untyped-def]
    clean_settings.setenv("DATABASE_URL", migrated_url)
    result = CliRunner().invoke(main, ["health", "worker"])
    assert result.exit_code == 1 and "no worker on this host" in result.output
    beat(db, process_name(99))
    db.commit()
    result = CliRunner().invoke(main, ["health", "worker"])
    assert result.exit_code == 0, result.output

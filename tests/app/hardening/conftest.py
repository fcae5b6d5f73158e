"""Fixtures of the hardening tests: the app on the test database, a participant in the editor,
and the app served by a real uvicorn (thread pool, event loop and all) where that matters."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
import uvicorn
from fastapi import FastAPI
from sqlalchemy import Engine, select
from sqlalchemy.orm import Session

from app.core.db import make_session_factory
from app.models import StudySession
from tests.fixtures.runs import worker_beating
from tests.fixtures.web import Bot, enrol_committed, load_bundled, make_app, private_broker, web_settings

MakeApp = Callable[..., FastAPI]


@pytest.fixture
def make(engine: Engine, db: Session, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[MakeApp]:
    """Make the app on the test database with these settings; jobs go to a broker in tmp_path."""
    with private_broker(tmp_path, monkeypatch):

        def build(sessions: Any = None, **fields: Any) -> FastAPI:
            return make_app(web_settings(str(tmp_path), **fields), sessions or make_session_factory(engine))

        yield build


@pytest.fixture
def app(make: MakeApp) -> FastAPI:
    """The app with the default settings."""
    return make()


def in_editor(app: FastAPI, db: Session, study: str = "demo") -> tuple[Bot, StudySession]:
    """A new participant of ``study`` in their first session's editor, and that session."""
    enrolled = enrol_committed(db, load_bundled(db, study))[0]
    bot = Bot(app)
    bot.through_intake(f"/join/{enrolled.token}")
    bot.submit("/s/tutorial")
    assert bot.path == "/s/editor", bot.path
    session = db.scalar(
        select(StudySession).where(
            StudySession.participant_id == enrolled.participant.id, StudySession.number == 1
        )
    )
    assert session is not None
    return bot, session


def with_worker(db: Session) -> None:
    """A worker heartbeat, so that test runs are queued."""
    worker_beating(db)


def free_port() -> int:
    """A TCP port nobody listens on now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@contextmanager
def served(app: FastAPI, **options: Any) -> Iterator[str]:
    """The app behind a real uvicorn on a free port, until the block ends; its base URL."""
    port = free_port()
    config = uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", **options)
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.02)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(timeout=30)

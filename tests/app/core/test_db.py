"""Engines and sessions."""

from __future__ import annotations

from datetime import UTC
from pathlib import Path

import pytest
from sqlalchemy import Engine

from app.core.db import make_engine, make_session_factory, utcnow
from tests.fixtures.runs import make_run


def pragma(engine: Engine, name: str) -> object:
    """An SQLite pragma's value on a new connection of the engine."""
    with engine.connect() as connection:
        return connection.exec_driver_sql(f"PRAGMA {name}").scalar()


def test_utcnow_is_aware_utc() -> None:
    assert utcnow().tzinfo is UTC


@pytest.mark.db
def test_sqlite_engines_create_their_folder_and_set_every_connection_up(tmp_path: Path) -> None:
    engine = make_engine(f"sqlite:///{tmp_path}/new/folder/sasslab.db")
    try:
        assert pragma(engine, "journal_mode") == "wal"
        assert pragma(engine, "busy_timeout") == 30_000
        assert pragma(engine, "foreign_keys") == 1
        assert (tmp_path / "new" / "folder" / "sasslab.db").exists()
    finally:
        engine.dispose()


@pytest.mark.db
def test_in_memory_sqlite_needs_no_folder() -> None:
    engine = make_engine("sqlite://")
    try:
        assert pragma(engine, "foreign_keys") == 1
    finally:
        engine.dispose()


def test_postgresql_engines_check_connections_before_use() -> None:
    engine = make_engine("postgresql+psycopg://nobody@127.0.0.1:1/none")
    assert engine.pool._pre_ping is True


@pytest.mark.db
def test_objects_stay_readable_after_commit(engine: Engine) -> None:
    session = make_session_factory(engine)()
    run = make_run()
    session.add(run)
    session.commit()
    session.close()
    assert run.status == "queued" and run.id is not None

"""Database engines, sessions and migrations, the same way for SQLite and PostgreSQL."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config
from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import URL, make_url
from sqlalchemy.orm import Session, sessionmaker

PROJECT_ROOT = Path(__file__).resolve().parents[2]
"""The checkout's root, which holds alembic.ini and migrations/."""

SQLITE_BUSY_TIMEOUT_MS = 30_000
"""How long an SQLite connection waits for another process's write lock before failing."""


def utcnow() -> datetime:
    """The current time, timezone-aware, in UTC."""
    return datetime.now(UTC)


def make_engine(url: str | URL, pool_size: int | None = None) -> Engine:
    """An engine set up for the backend the URL names; ``pool_size`` fixes how many connections
    it keeps (and caps it there), for the web app's gate to match."""
    url = make_url(url)
    # Error messages and logs never carry statement parameters: they hold participants' code.
    options: dict[str, Any] = {"hide_parameters": True}
    if pool_size is not None:
        options.update(pool_size=pool_size, max_overflow=0)
    if url.get_backend_name() == "sqlite":
        return _make_sqlite_engine(url, options)
    # Connections idle in the pool die when the server restarts; pre-ping replaces them.
    return create_engine(url, pool_pre_ping=True, **options)


def _make_sqlite_engine(url: URL, options: dict[str, Any]) -> Engine:
    """An SQLite engine shared by the web app's threads and safe next to worker processes."""
    path = _sqlite_file(url)
    if path is None:
        options.pop("pool_size", None)
        options.pop("max_overflow", None)
    else:
        make_private_file(path)
    # The web server hands connections between threads; the pool keeps one thread per connection.
    engine = create_engine(url, connect_args={"check_same_thread": False}, **options)
    event.listen(engine, "connect", _configure_sqlite_connection)
    return engine


def make_private_file(path: Path) -> None:
    """Create the database file readable by its owner only (SQLite gives its -wal and -shm files
    the same mode), in a folder others cannot list: it holds participants' code and answers."""
    if not path.parent.exists():
        path.parent.mkdir(parents=True, mode=0o700)
    if not path.exists():
        path.touch(mode=0o600)
    if path.stat().st_mode & 0o077:
        with suppress(OSError):  # someone else's file: theirs to protect
            path.chmod(0o600)


def _sqlite_file(url: URL) -> Path | None:
    """The database file an SQLite URL names, or None for an in-memory or URI database."""
    database = url.database
    if not database or database == ":memory:" or database.startswith("file:"):
        return None
    return Path(database)


def _configure_sqlite_connection(dbapi_connection: Any, _record: Any) -> None:
    """Turn on WAL, a busy timeout and foreign keys, which SQLite sets per connection."""
    cursor = dbapi_connection.cursor()
    try:
        # WAL lets the web app read while a worker writes batches.
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
        # Without this, ON DELETE CASCADE and every foreign key are ignored.
        cursor.execute("PRAGMA foreign_keys=ON")
    finally:
        cursor.close()


def make_session_factory(engine: Engine) -> sessionmaker[Session]:
    """Sessions whose objects stay readable after commit (results are returned after the edge commits)."""
    return sessionmaker(bind=engine, expire_on_commit=False)


def alembic_config(url: str | URL | None = None) -> Config:
    """Alembic's configuration for this project, usable from any working directory."""
    config = Config(str(PROJECT_ROOT / "alembic.ini"))
    # The ini's paths are relative to its own folder (%(here)s), so any cwd works; its logging
    # setup is for the alembic command only and would replace the app's.
    config.attributes["configure_logging"] = False
    if url is not None:
        # Passed as an attribute, not an ini option: configparser would read a '%' in a
        # password as interpolation, and the URL stays out of anything Alembic prints.
        config.attributes["url"] = url
    return config


def upgrade(url: str | URL | None = None, revision: str = "head") -> None:
    """Migrate the database at url (default: the settings' database) to revision."""
    command.upgrade(alembic_config(url), revision)


@contextmanager
def scratch_database(server_url: str | None, folder: Path, prefix: str = "sasslab_scratch") -> Iterator[str]:
    """An empty database: an SQLite file in ``folder``, or a new one on the given server."""
    if server_url is None:
        yield f"sqlite:///{folder / 'sasslab.db'}"
        return
    with temporary_postgres_database(make_url(server_url), prefix) as url:
        yield url


@contextmanager
def temporary_postgres_database(server: URL, prefix: str = "sasslab_scratch") -> Iterator[str]:
    """A new, uniquely named database on the server, dropped afterwards."""
    # Made through the maintenance database, so each user (a test session, a benchmark) starts
    # from nothing, and parallel or interrupted ones never see each other's tables.
    name = f"{prefix}_{uuid.uuid4().hex[:12]}"
    admin = create_engine(server.set(database="postgres"), isolation_level="AUTOCOMMIT")
    try:
        with admin.connect() as connection:
            connection.exec_driver_sql(f'CREATE DATABASE "{name}"')
        yield server.set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as connection:
            connection.exec_driver_sql(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
        admin.dispose()

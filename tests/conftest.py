"""Configuration shared by every test package, and their databases.

Databases are SQLite files by default, PostgreSQL when SASSLAB_TEST_DATABASE_URL names a server.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import AbstractContextManager
from pathlib import Path

import pytest
from sqlalchemy import Engine
from sqlalchemy.orm import Session

from app.core.config import get_settings
from app.core.db import make_engine, make_session_factory, scratch_database, upgrade
from app.models import Base

TEST_DATABASE_URL_ENV = "SASSLAB_TEST_DATABASE_URL"


def pytest_configure(config: pytest.Config) -> None:
    """Register the markers the suite uses."""
    config.addinivalue_line(
        "markers", "db: touches a database (SQLite in tmp_path, or SASSLAB_TEST_DATABASE_URL when set)"
    )
    config.addinivalue_line(
        "markers", "sandbox: runs participant code in the real bubblewrap jail (skipped without bwrap)"
    )
    config.addinivalue_line(
        "markers", "browser: drives Debian's headless Chromium with Playwright (skipped without it)"
    )
    config.addinivalue_line(
        "markers", "integration: starts real worker processes, brokers (embedded and Redis) and databases"
    )
    config.addinivalue_line(
        "markers", "slow: takes minutes (compiles the whole engine); runs only with SASSLAB_SLOW_TESTS=1"
    )


def temporary_database(directory: Path) -> AbstractContextManager[str]:
    """The URL of an empty database: on the configured PostgreSQL server, else an SQLite file."""
    return scratch_database(os.environ.get(TEST_DATABASE_URL_ENV) or None, directory, "sasslab_test")


@pytest.fixture
def database_url(tmp_path: Path) -> Iterator[str]:
    """An empty, unmigrated database of its own for one test."""
    with temporary_database(tmp_path) as url:
        yield url


@pytest.fixture(scope="session")
def migrated_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A database migrated to head, once per test session."""
    with temporary_database(tmp_path_factory.mktemp("db")) as url:
        upgrade(url)
        yield url


@pytest.fixture(scope="session")
def engine(migrated_url: str) -> Iterator[Engine]:
    """The engine on the migrated database."""
    engine = make_engine(migrated_url)
    yield engine
    engine.dispose()


@pytest.fixture
def db(engine: Engine) -> Iterator[Session]:
    """A session on the migrated database, which is emptied again after the test."""
    # Emptying rather than rolling back lets a test commit, as the worker and web edges do.
    session = make_session_factory(engine)()
    try:
        yield session
    finally:
        session.rollback()
        session.close()
        with engine.begin() as connection:
            for table in reversed(Base.metadata.sorted_tables):
                connection.execute(table.delete())


SETTINGS_ENV = (
    "DATABASE_URL",
    "REDIS_URL",
    "SASSLAB_DATA_DIR",
    "SASSLAB_DEV_ALLOW_UNSANDBOXED",
    "WORKER_CONCURRENCY",
    "STALE_AFTER_SECONDS",
    "MAX_ATTEMPTS",
    "REQUEUE_QUEUED_AFTER_SECONDS",
    "SASSLAB_SECRETS_DIR",
)


@pytest.fixture
def clean_settings(monkeypatch: pytest.MonkeyPatch) -> Iterator[pytest.MonkeyPatch]:
    """No platform variables in the environment, and get_settings re-read before and after."""
    for name in SETTINGS_ENV:
        monkeypatch.delenv(name, raising=False)
    get_settings.cache_clear()
    yield monkeypatch
    get_settings.cache_clear()

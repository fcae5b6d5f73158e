"""Fixtures of tests/app: a clean environment for the settings (the databases are in tests/conftest.py)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from app.core.config import get_settings

SETTINGS_ENV = (
    "DATABASE_URL",
    "REDIS_URL",
    "SASSLAB_DATA_DIR",
    "SASSLAB_DEV_ALLOW_UNSANDBOXED",
    "WORKER_CONCURRENCY",
    "STALE_AFTER_SECONDS",
    "MAX_ATTEMPTS",
    "REQUEUE_QUEUED_AFTER_SECONDS",
)


@pytest.fixture
def clean_settings(monkeypatch: pytest.MonkeyPatch) -> Iterator[pytest.MonkeyPatch]:
    """No platform variables in the environment, and get_settings re-read before and after."""
    for name in SETTINGS_ENV:
        monkeypatch.delenv(name, raising=False)
    get_settings.cache_clear()
    yield monkeypatch
    get_settings.cache_clear()

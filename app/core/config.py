"""Settings read from the environment, and from secret files beside it."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


def _default_data_dir() -> Path:
    """Where the platform keeps its files when nothing else is configured."""
    return Path.home() / ".local" / "share" / "sasslab"


class Settings(BaseSettings):
    """The platform's settings; each field is read from the environment variable named beside it."""

    # SASSLAB_SECRETS_DIR (read by get_settings) names a folder such as Docker's /run/secrets in
    # which each variable may also be a file of its name (DATABASE_URL, REDIS_URL,
    # SASSLAB_SECRET_KEY, any other), its value with surrounding whitespace (the file's final
    # newline) stripped, so that passwords stay out of the environment. The environment wins
    # over a file.

    # No prefix: DATABASE_URL and REDIS_URL are the names hosting services set. A field whose
    # variable is not its upper-cased name carries an alias and answers to that name only:
    # populate_by_name would also read ALLOW_UNSANDBOXED from the environment, a second, quiet
    # way to turn the sandbox off. So code passes aliases too, and extra="forbid" refuses a
    # field name given by mistake instead of ignoring it. An empty variable (DATABASE_URL= in a
    # compose file) counts as unset.
    model_config = SettingsConfigDict(env_prefix="", extra="forbid", env_ignore_empty=True)

    # Both URLs may hold passwords: repr=False keeps them out of logs and tracebacks.
    database_url: str | None = Field(default=None, alias="DATABASE_URL", repr=False)
    """DATABASE_URL: an SQLAlchemy URL; None means SQLite in data_dir."""
    redis_url: str | None = Field(default=None, alias="REDIS_URL", repr=False)
    """REDIS_URL: the Celery broker and the web processes' shared rate limits; None means the
    embedded broker in broker_dir, and each web process counting its own."""
    data_dir: Path = Field(default_factory=_default_data_dir, alias="SASSLAB_DATA_DIR")
    """SASSLAB_DATA_DIR: the SQLite database and the embedded broker live here."""
    allow_unsandboxed: bool = Field(default=False, alias="SASSLAB_DEV_ALLOW_UNSANDBOXED")
    """SASSLAB_DEV_ALLOW_UNSANDBOXED: run participant code without a sandbox (development only)."""
    worker_concurrency: int = Field(default=2, ge=1)
    """WORKER_CONCURRENCY: runs one worker process executes at once."""
    stale_after_seconds: float = Field(default=30.0, gt=0)
    """STALE_AFTER_SECONDS: a running run with no heartbeat for this long is stale."""
    max_attempts: int = Field(default=2, ge=1)
    """MAX_ATTEMPTS: how many times a run is started before it is failed for good."""
    requeue_queued_after_seconds: float = Field(default=120.0, gt=0)
    """REQUEUE_QUEUED_AFTER_SECONDS: a run queued this long without starting is sent again."""

    secret_key: str | None = Field(default=None, alias="SASSLAB_SECRET_KEY", repr=False)
    """SASSLAB_SECRET_KEY: signs participants' and researchers' cookies; None means a key
    generated once and kept in data_dir/secret_key."""
    base_url: str = Field(default="http://127.0.0.1:8000", alias="SASSLAB_BASE_URL")
    """SASSLAB_BASE_URL: the address participants reach, used in printed links."""
    code_max_bytes: int = Field(default=65_536, ge=1024)
    """CODE_MAX_BYTES: the largest participant file accepted."""
    runs_per_minute: int = Field(default=6, ge=1)
    """RUNS_PER_MINUTE: test runs one participant may start in a minute."""
    saves_per_minute: int = Field(default=120, ge=1)
    """SAVES_PER_MINUTE: autosaves one participant may make in a minute."""
    joins_per_minute: int = Field(default=20, ge=1)
    """JOINS_PER_MINUTE: code or login attempts one address may make in a minute."""
    deadline_sweep_seconds: float = Field(default=2.0, gt=0)
    """DEADLINE_SWEEP_SECONDS: how often the scheduler submits sessions past their deadline."""
    secure_cookies: bool = Field(default=False, alias="SASSLAB_SECURE_COOKIES")
    """SASSLAB_SECURE_COOKIES: send cookies over HTTPS only (set it behind TLS)."""
    checks_per_minute: int = Field(default=60, ge=1)
    """CHECKS_PER_MINUTE: static checks one participant may ask for in a minute."""
    db_pool_size: int = Field(default=20, ge=2)
    """DB_POOL_SIZE: database connections one web process keeps; one is kept for the scheduler."""
    db_wait_seconds: float = Field(default=10.0, gt=0)
    """DB_WAIT_SECONDS: how long a request waits for a free connection before "busy, try again"."""
    requests_in_flight: int = Field(default=6, ge=1)
    """REQUESTS_IN_FLIGHT: requests one participant or researcher may have open at once (event
    streams apart); the next one is refused with 429 at once."""
    address_requests_in_flight: int = Field(default=20, ge=1)
    """ADDRESS_REQUESTS_IN_FLIGHT: the same for requests not signed in, per address."""
    event_streams: int = Field(default=4, ge=1)
    """EVENT_STREAMS: live-curve event streams one participant may hold open at once."""
    body_max_bytes: int = Field(default=65_536, ge=1024)
    """BODY_MAX_BYTES: the largest request body of a form (the editor's calls take CODE_MAX_BYTES)."""
    trusted_proxies: str = Field(default="", alias="SASSLAB_TRUSTED_PROXIES")
    """SASSLAB_TRUSTED_PROXIES: addresses of reverse proxies whose X-Forwarded-For is believed
    (comma-separated, as uvicorn's --forwarded-allow-ips); empty: none, the peer is the client."""
    worker_silent_after_seconds: float = Field(default=20.0, gt=0)
    """WORKER_SILENT_AFTER_SECONDS: a worker with no heartbeat this long is gone; with none left,
    test runs are refused and queued ones fail with a message."""

    @field_validator("data_dir")
    @classmethod
    def _absolute_data_dir(cls, value: Path) -> Path:
        """Expand ~ and anchor relative paths, so the web app and workers agree whatever their cwd."""
        return value.expanduser().absolute()

    @property
    def effective_database_url(self) -> str:
        """DATABASE_URL, or the SQLite file in data_dir."""
        return self.database_url or f"sqlite:///{self.data_dir / 'sasslab.db'}"

    @property
    def broker_dir(self) -> Path:
        """The embedded broker's folder."""
        return self.data_dir / "broker"


SECRETS_DIR_ENV = "SASSLAB_SECRETS_DIR"


class SecretsDirMissing(RuntimeError):
    """SASSLAB_SECRETS_DIR names no folder (a typo there must not start the platform on other settings)."""


def secrets_dir() -> Path | None:
    """The folder SASSLAB_SECRETS_DIR names, if it is set (empty counts as unset)."""
    named = os.environ.get(SECRETS_DIR_ENV)
    if not named:
        return None
    folder = Path(named).expanduser().absolute()
    if not folder.is_dir():
        raise SecretsDirMissing(f"{SECRETS_DIR_ENV} is {named!r}, but {folder} is not a folder")
    return folder


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process's settings, read once; tests call get_settings.cache_clear() after changing env."""
    # Typed from the fields alone, the constructor hides the sources' options BaseSettings takes.
    return Settings(_secrets_dir=secrets_dir())  # type: ignore[call-arg]

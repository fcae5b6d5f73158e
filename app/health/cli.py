"""`sasslab health web|worker`: exit 0 when healthy, 1 with the reason (for container checks)."""

from __future__ import annotations

import json
import urllib.error
import urllib.request

import click

TIMEOUT_SECONDS = 5.0


@click.group()
def health() -> None:
    """Health checks for containers and service managers."""


@health.command("web")
@click.option("--url", default="http://127.0.0.1:8000/healthz", show_default=True)
def health_web(url: str) -> None:
    """The web process at URL serves pages and reaches the database."""
    try:
        with urllib.request.urlopen(url, timeout=TIMEOUT_SECONDS) as answer:
            status = json.load(answer).get("status")
    except (urllib.error.URLError, OSError, ValueError) as error:
        raise click.ClickException(f"{url}: {error}") from None
    if status != "ok":
        raise click.ClickException(f"{url}: {status}")
    click.echo("web: ok")


@health.command("worker")
def health_worker() -> None:
    """A worker on this host stamped its heartbeat within WORKER_SILENT_AFTER_SECONDS."""
    from app.core.config import get_settings
    from app.core.db import make_engine, make_session_factory
    from app.health.service import host_worker_beats

    settings = get_settings()
    engine = make_engine(settings.effective_database_url)
    try:
        with make_session_factory(engine)() as db:
            beating = host_worker_beats(db, settings.worker_silent_after_seconds)
    finally:
        engine.dispose()
    if not beating:
        raise click.ClickException("no worker on this host has stamped its heartbeat recently")
    click.echo("worker: ok")

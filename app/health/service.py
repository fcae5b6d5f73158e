"""What a health check looks at: the database answers; a worker's heartbeat is fresh."""

from __future__ import annotations

from datetime import timedelta

from sqlalchemy import select, text
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.hostid import process_host
from app.models import WorkerHeartbeat


def database_answers(db: Session) -> bool:
    """True when the database runs a query."""
    return db.scalar(text("SELECT 1")) == 1


def host_worker_beats(db: Session, silent_after: float, host: str | None = None) -> bool:
    """True when a worker of this host and PID namespace (by default) stamped its heartbeat
    within ``silent_after`` seconds: it has started, reaches the database and its sweep runs."""
    host = host or process_host()
    since = utcnow() - timedelta(seconds=silent_after)
    fresh = select(WorkerHeartbeat.name).where(
        WorkerHeartbeat.name.startswith(f"{host}:", autoescape=True), WorkerHeartbeat.seen_at >= since
    )
    return db.scalar(fresh.limit(1)) is not None

"""Send jobs to the workers by task name, once the transaction that made their rows commits.

A job sent before its commit could reach a worker before its row exists (or after a rollback
that removed it); one sent after is never lost to that race.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from typing import Any

from celery import Celery
from sqlalchemy import event
from sqlalchemy.orm import Session

from app.core.config import get_settings
from app.core.queue import make_celery

PENDING = "sasslab_pending_jobs"


@dataclass(frozen=True)
class Job:
    """A task to send: its name, its keyword arguments (ids only) and its time limits."""

    name: str
    kwargs: dict[str, Any]
    soft_time_limit: float | None = None
    time_limit: float | None = None
    options: dict[str, Any] = field(default_factory=dict)


@cache
def sender() -> Celery:
    """The Celery client jobs are sent with (no worker code is imported)."""
    return make_celery(get_settings(), main="sasslab-sender")


def send(job: Job) -> None:
    """Send a job now."""
    sender().send_task(
        job.name,
        kwargs=job.kwargs,
        soft_time_limit=job.soft_time_limit,
        time_limit=job.time_limit,
        **job.options,
    )


def enqueue_after_commit(db: Session, job: Job) -> None:
    """Send ``job`` when ``db`` next commits; drop it if ``db`` rolls back."""
    pending: list[Job] | None = db.info.get(PENDING)
    if pending is None:
        pending = db.info[PENDING] = []
        event.listen(db, "after_commit", _send_pending)
        event.listen(db, "after_soft_rollback", _drop_pending)
    pending.append(job)


def _send_pending(db: Session) -> None:
    jobs: list[Job] = db.info.get(PENDING, [])
    db.info[PENDING] = []
    for job in jobs:
        send(job)


def _drop_pending(db: Session, _transaction: Any) -> None:
    db.info[PENDING] = []

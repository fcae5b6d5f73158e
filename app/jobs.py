"""Send jobs to the workers by task name, once the transaction that made their rows commits.

A job sent before its commit could reach a worker before its row exists (or after a rollback
that removed it); one sent after is never lost to that race.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cache
from typing import Any

from celery import Celery
from sqlalchemy import event
from sqlalchemy.orm import Session

from app.core.config import get_settings
from app.core.queue import make_celery

PENDING = "sasslab_pending_jobs"
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Job:
    """A task to send: its name, its keyword arguments (ids only) and its time limits."""

    name: str
    kwargs: dict[str, Any]
    soft_time_limit: float | None = None
    time_limit: float | None = None
    options: dict[str, Any] = field(default_factory=dict)


SEND_TIMEOUT_SECONDS = 3.0
"""A broker that does not answer fails a send within seconds: the participant is told at once."""


@cache
def sender() -> Celery:
    """The Celery client jobs are sent with (no worker code is imported)."""
    settings = get_settings()
    celery = make_celery(settings, main="sasslab-sender")
    celery.conf.task_publish_retry_policy = {"max_retries": 2, "interval_start": 0.2, "interval_step": 0.5}
    if settings.redis_url:
        celery.conf.broker_transport_options = {
            **celery.conf.broker_transport_options,
            "socket_connect_timeout": SEND_TIMEOUT_SECONDS,
            "socket_timeout": SEND_TIMEOUT_SECONDS,
        }
    return celery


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


class QueueUnavailable(Exception):
    """Jobs whose rows were committed could not be sent: the broker did not take them."""

    def __init__(self, jobs: list[Job]) -> None:
        super().__init__(f"the broker refused {len(jobs)} job(s): {', '.join(job.name for job in jobs)}")
        self.jobs = jobs


def _send_pending(db: Session) -> None:
    """Send the committed transaction's jobs; QueueUnavailable names those the broker refused
    (the others were sent), so the caller can end their rows instead of leaving them queued."""
    jobs: list[Job] = db.info.get(PENDING, [])
    db.info[PENDING] = []
    unsent = []
    for job in jobs:
        try:
            send(job)
        except Exception:
            log.exception("could not send %s %s to the broker", job.name, job.kwargs)
            unsent.append(job)
    if unsent:
        raise QueueUnavailable(unsent)


def _drop_pending(db: Session, _transaction: Any) -> None:
    db.info[PENDING] = []

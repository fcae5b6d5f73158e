"""The job queue's configuration, shared by the web side (which sends) and the workers.

With REDIS_URL the broker is Redis; without it, Kombu's filesystem transport in the data
folder: a real broker that needs no server, for one machine. Tasks are named
("sasslab.run"), so senders never import the worker's code.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from celery import Celery

from app.core.config import Settings

QUEUE = "runs"
VISIBILITY_TIMEOUT = 4 * 3600
"""Seconds Redis waits before handing an unacknowledged run to another worker; the stale-run
sweep finds a dead worker's runs long before (``stale_after_seconds``)."""


def broker_options(settings: Settings) -> dict[str, Any]:
    """The broker's URL and transport options."""
    if settings.redis_url:
        return {
            "broker_url": settings.redis_url,
            "broker_transport_options": {"visibility_timeout": VISIBILITY_TIMEOUT},
        }
    messages = embedded_broker_folder(settings.broker_dir, "messages")
    control = embedded_broker_folder(settings.broker_dir, "control")
    return {
        "broker_url": "filesystem://",
        "broker_transport_options": {
            "data_folder_in": str(messages),
            "data_folder_out": str(messages),
            "control_folder": str(control),
            "store_processed": False,
            "polling_interval": 0.1,
        },
    }


def embedded_broker_folder(base: Path, name: str) -> Path:
    """One of the embedded broker's folders, made if missing."""
    folder = base / name
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def celery_config(settings: Settings) -> dict[str, Any]:
    """Celery's settings: runs are acknowledged late, one at a time, and never silently lost."""
    return {
        **broker_options(settings),
        "task_default_queue": QUEUE,
        "task_acks_late": True,
        "task_reject_on_worker_lost": True,
        "worker_prefetch_multiplier": 1,
        "task_ignore_result": True,
        "task_serializer": "json",
        "accept_content": ["json"],
        "broker_connection_retry_on_startup": True,
        "broker_connection_max_retries": None,
        # Remote control needs fanout exchanges, which the filesystem transport lacks;
        # cancellation goes through the database instead, on both brokers.
        "worker_enable_remote_control": False,
        "worker_send_task_events": False,
        "worker_hijack_root_logger": False,
    }


def make_celery(settings: Settings, main: str = "sasslab") -> Celery:
    """A Celery application configured from the settings."""
    celery = Celery(main)
    celery.conf.update(celery_config(settings))
    return celery

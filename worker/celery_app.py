"""The workers' Celery application: the shared configuration, the tasks, and the sweep.

Each worker's main process sweeps the database every few seconds for runs a dead worker
left running (and for queued runs whose message a restarted broker lost), so a run is never
stuck: it is run again or failed with a reason.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

from celery import Celery
from celery.signals import worker_process_init, worker_ready, worker_shutdown

from app.core.config import get_settings
from app.core.hostid import process_name
from app.core.queue import make_celery

log = logging.getLogger("sasslab.worker")
SWEEP_SECONDS = 5.0

app: Celery = make_celery(get_settings())
app.conf.include = ["worker.tasks"]
_stop_sweeping = threading.Event()


@worker_process_init.connect
def _prepare_pool_process(**_: Any) -> None:
    """Fresh database connections (not the parent's), and a sandbox child ready for the first run."""
    from app.rl.limits import limits_for
    from worker.runner import forget_connections, keep_spare

    forget_connections()
    keep_spare(limits_for("default", "default").tmp_mb)


@worker_ready.connect
def _start_sweeping(**_: Any) -> None:
    _beat()  # before Celery says "ready": from then on the web side starts runs
    threading.Thread(target=_sweep_forever, name="sasslab-sweep", daemon=True).start()


@worker_shutdown.connect
def _stop(**_: Any) -> None:
    _stop_sweeping.set()
    _forget()


WORKER_NAME = process_name()
"""This worker's heartbeat row: the web side refuses test runs while no worker beats."""


def _beat() -> None:
    """Stamp this worker's heartbeat (the database may be restarting: the next beat will do)."""
    from app.runs.service import beat
    from worker.runner import transaction

    try:
        with transaction() as db:
            beat(db, WORKER_NAME)
    except Exception:
        log.exception("heartbeat failed")


def _forget() -> None:
    """Remove the heartbeat of this stopping worker."""
    from app.runs.service import forget_worker
    from worker.runner import transaction

    try:
        with transaction() as db:
            forget_worker(db, WORKER_NAME)
    except Exception:
        log.exception("could not remove the heartbeat")


def _sweep_forever() -> None:
    from worker.runner import sweep

    # The heartbeat comes with the sweep, a few times within WORKER_SILENT_AFTER_SECONDS.
    settings = get_settings()
    interval = min(SWEEP_SECONDS, settings.stale_after_seconds / 2, settings.worker_silent_after_seconds / 4)
    while not _stop_sweeping.wait(interval):
        _beat()
        try:
            requeued, resent = sweep()
        except Exception:  # the database may be restarting: try again next time
            log.exception("sweep failed")
            continue
        if requeued or resent:
            log.warning(
                "sweep: runs %s queued again after their worker stopped; %s sent again", requeued, resent
            )

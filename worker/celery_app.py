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
    threading.Thread(target=_sweep_forever, name="sasslab-sweep", daemon=True).start()


@worker_shutdown.connect
def _stop(**_: Any) -> None:
    _stop_sweeping.set()


def _sweep_forever() -> None:
    from worker.runner import sweep

    interval = min(SWEEP_SECONDS, get_settings().stale_after_seconds / 2)
    while not _stop_sweeping.wait(interval):
        try:
            requeued, resent = sweep()
        except Exception:  # the database may be restarting: try again next time
            log.exception("sweep failed")
            continue
        if requeued or resent:
            log.warning(
                "sweep: runs %s queued again after their worker stopped; %s sent again", requeued, resent
            )

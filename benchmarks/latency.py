"""How long a batch takes from the sandbox child to a committed row: the live curve's delay.

``sasslab bench --latency [--database-url URL]`` runs one Pursuit participant test (1,000
batches) through the worker's own runner, in this process, on a fresh database (SQLite in a
temporary folder unless a URL is given), and reports the delay of every batch: the row's
``stored_at`` (committed by the runner) minus its ``emitted_at`` (the child's clock).
"""

from __future__ import annotations

import os
import statistics
import tempfile
from collections.abc import Callable
from typing import Any

from sqlalchemy import select

from app.core.config import get_settings
from app.core.db import upgrade
from app.jobs import sender
from app.models import RunBatch
from app.rl.limits import limits_for
from app.rl.runs import RunRequest
from app.runs import service
from worker import runner

Log = Callable[[str], None]


def use_database(url: str, folder: str) -> None:
    """Point this process's settings (runner, sender) at ``url`` and a scratch data folder."""
    os.environ["DATABASE_URL"] = url
    os.environ["SASSLAB_DATA_DIR"] = folder
    os.environ.pop("REDIS_URL", None)
    get_settings.cache_clear()
    sender.cache_clear()
    runner.sessions.cache_clear()


def run_latency_benchmark(database_url: str | None = None, log: Log = print) -> dict[str, Any]:
    """Delays of the batches of one Pursuit participant test, stored by the worker's runner."""
    with tempfile.TemporaryDirectory(prefix="sasslab-latency-") as folder:
        url = database_url or f"sqlite:///{folder}/latency.db"
        upgrade(url)
        use_database(url, folder)
        request = RunRequest("pursuit-v1", "Q", seed=1)
        with runner.transaction() as db:
            run = service.create_test_run(
                db, request, limits_for(request.domain, request.procedure).as_dict()
            )
            db.flush()
            run_id = run.id
        outcome = runner.execute_run(run_id)
        with runner.transaction() as db:
            batches = db.scalars(select(RunBatch).where(RunBatch.run_id == run_id)).all()
            delays = sorted((b.stored_at - b.emitted_at).total_seconds() for b in batches)
        runner.forget_connections()
    median, p95 = statistics.median(delays), delays[int(0.95 * len(delays))]
    log(
        f"{len(delays)} batches on {url.split(':', 1)[0]} ({outcome}): median {median * 1000:.1f} ms, "
        f"p95 {p95 * 1000:.1f} ms, max {delays[-1] * 1000:.1f} ms from the child's line to the committed row"
    )
    return {
        "database": url.split(":", 1)[0],
        "outcome": outcome,
        "batches": len(delays),
        "median_seconds": median,
        "p95_seconds": p95,
        "max_seconds": delays[-1],
    }

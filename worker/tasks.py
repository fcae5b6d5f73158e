"""The tasks, as thin as views: ids in, the runner does the work."""

from __future__ import annotations

import logging

from celery.exceptions import SoftTimeLimitExceeded

from worker import runner
from worker.celery_app import app

log = logging.getLogger("sasslab.tasks")


@app.task(name="sasslab.run")
def run(run_id: int) -> str:
    """Execute one run (a participant's test run or one repetition of an evaluation)."""
    try:
        outcome = runner.execute_run(run_id)
    except SoftTimeLimitExceeded:
        outcome = "stopped at the task's time limit; the sweep will fail or repeat it"
    log.info("run %s: %s", run_id, outcome)
    return outcome


@app.task(name="sasslab.evaluate")
def evaluate(evaluation_id: int) -> list[int]:
    """Fan an evaluation out into its repetition runs."""
    return runner.fan_out(evaluation_id)

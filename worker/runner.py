"""Execute a run: claim it, start its sandbox child, store each batch as it arrives, finish it.

Each batch is committed the moment the child emits it (the live curve reads the table); the
run's heartbeat and cancel flag are checked four times a second, so a cancel kills the
child at once and a worker that lost the run (a sweep gave it to another) stops writing.
"""

from __future__ import annotations

import logging
import os
import threading
import time
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from typing import Any

from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy.orm import Session, sessionmaker

from app.core.config import Settings, get_settings
from app.core.db import make_engine, make_session_factory
from app.core.hostid import process_host, process_name
from app.models.run import RunStatus
from app.rl.limits import Limits
from app.runs import service
from app.runs.service import Claim, Ending
from worker.sandbox.jail import Jail, find_jail
from worker.sandbox.supervisor import Child, Outcome, internal_error, limit_error, run_sandboxed
from worker.scoring import scored

log = logging.getLogger("sasslab.runner")
HEARTBEAT_SECONDS = 2.0
POLL_SECONDS = 0.25
"""How often a run being scored checks for a cancel (and beats, every HEARTBEAT_SECONDS)."""


@cache
def sessions() -> sessionmaker[Session]:
    """This process's session factory (made after the fork: connections are not shared)."""
    return make_session_factory(make_engine(get_settings().effective_database_url))


@contextmanager
def transaction() -> Iterator[Session]:
    """A session committed on success, rolled back on error."""
    with sessions()() as db, db.begin():
        yield db


@cache
def jail() -> Jail:
    """The sandbox this worker runs children in (checked once per process)."""
    return find_jail(get_settings().allow_unsandboxed)


def worker_name() -> str:
    """host:pid of this process, the host naming its PID namespace too."""
    return process_name()


def worker_alive(name: str) -> bool:
    """Whether a worker process is alive; True when it is on another host (only its heartbeat tells)."""
    host, _, pid = name.rpartition(":")
    if host != process_host() or not pid.isdigit():
        return True
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def execute_run(run_id: int, settings: Settings | None = None) -> str:
    """Run ``run_id`` to its end if this worker can claim it; what happened, for the log."""
    settings = settings or get_settings()
    with transaction() as db:
        claim = service.claim_run(
            db, run_id, worker_name(), settings.stale_after_seconds, settings.max_attempts, worker_alive
        )
    if claim is None:
        return "skipped: finished, cancelled or running elsewhere"
    store = BatchStore(claim, live=claim.evaluation_id is None)
    try:
        ending = ending_of(supervise(claim, store), jail().description)
    except SoftTimeLimitExceeded:
        ending = Ending(
            RunStatus.FAILED,
            error=limit_error("time_limit", "the run took too long"),
            detail="stopped at the Celery task's soft time limit",
        )
    except Exception:
        ending = Ending(RunStatus.FAILED, error=internal_error(), detail=traceback.format_exc())
    with transaction() as db:
        stored = service.finish_run(db, run_id, claim.attempt, ending, store.points_at_end(ending))
    if ending.detail:
        log.error("run %s attempt %s: %s", run_id, claim.attempt, ending.detail)
    if claim.evaluation_id is not None:
        with transaction() as db:
            service.finish_evaluation_if_done(db, claim.evaluation_id)
    return f"{ending.status.value}" if stored else "lost: another attempt owns the run"


_spare: list[Child] = []
"""The child waiting for this process's next run (started as the last run ended)."""


def supervise(claim: Claim, store: BatchStore) -> Outcome:
    """Run the claimed request in the sandbox, storing batches and watching for a cancel."""
    limits = Limits.from_dict(claim.limits)
    spare = _spare.pop() if _spare else None
    try:
        outcome = run_sandboxed(
            jail(), claim.request, limits, on_batches=store.add, should_cancel=store.should_stop, child=spare
        )
        with store.beating():  # reading and checking a large memo takes seconds before any point
            return scored(outcome, claim.request, lambda: store.must_stop)
    finally:
        keep_spare(limits.tmp_mb)


def keep_spare(tmp_mb: int) -> None:
    """Start the child for the next run now, so its start-up is not on anyone's clock."""
    try:
        _spare.append(Child(jail(), tmp_mb, spare=True))
    except OSError:
        log.exception("could not start a spare sandbox child")


class BatchStore:
    """Commits batches as they arrive (those that arrive together, together); tells the
    supervisor when to stop.

    A run nobody watches point by point (an evaluation's repetition, ``live=False``) keeps
    its points and has them written with its ending, in one statement: 32 workers then
    write once a repetition, not once a point, and the points written are the scores the
    trusted replay confirmed.
    """

    def __init__(self, claim: Claim, live: bool = True) -> None:
        self.claim = claim
        self.live = live
        self.counts: dict[int, int] = {}
        self.kept: list[tuple[int, dict[str, Any]]] = []
        self.must_stop = False
        self.last_beat = time.monotonic()

    def add(self, records: list[dict[str, Any]]) -> None:
        indexed = []
        for record in records:
            repetition = int(record["repetition"])
            indexed.append((self.counts.get(repetition, 0), record))
            self.counts[repetition] = indexed[-1][0] + 1
        if not self.live:
            self.kept.extend(indexed)
            return
        with transaction() as db:
            if not service.record_batches(db, self.claim.run_id, self.claim.attempt, indexed):
                self.must_stop = True
        self.last_beat = time.monotonic()

    def points_at_end(self, ending: Ending) -> list[tuple[int, dict[str, Any]]]:
        """The points to write with the ending: none for a live run (they are written), the
        stored result's for a succeeded one, none for one the replay disowned, else as sent."""
        if self.live or (ending.error or {}).get("kind") == service.UNVERIFIED:
            return []
        curves = (ending.result or {}).get("curves")
        if ending.status != RunStatus.SUCCEEDED or not curves:
            return self.kept
        scores = [score for curve in curves for score in curve]
        if len(scores) != len(self.kept):
            return self.kept
        return [
            (index, {**record, "score": score})
            for (index, record), score in zip(self.kept, scores, strict=True)
        ]

    @contextmanager
    def beating(self) -> Iterator[None]:
        """Keep the claim alive (and watch for a cancel) from a thread while the block runs."""
        done = threading.Event()

        def beat() -> None:
            while not done.wait(POLL_SECONDS) and not self.should_stop():
                pass

        thread = threading.Thread(target=beat, name=f"heartbeat-{self.claim.run_id}", daemon=True)
        thread.start()
        try:
            yield
        finally:
            done.set()
            thread.join()

    def should_stop(self) -> bool:
        if self.must_stop:
            return True
        with transaction() as db:
            if time.monotonic() - self.last_beat > HEARTBEAT_SECONDS:
                self.last_beat = time.monotonic()
                self.must_stop = not service.renew_claim(db, self.claim.run_id, self.claim.attempt)
            else:
                self.must_stop = service.cancel_requested(db, self.claim.run_id, self.claim.attempt)
        return self.must_stop


def ending_of(outcome: Outcome, sandbox: str) -> Ending:
    """The run's stored ending from the sandbox's outcome."""
    result = dict(outcome.result) if outcome.result else None
    if result is not None:
        result.pop("type", None)
        result.pop("error", None)
        result["output"] = outcome.output
        result["usage"] = {
            "cpu_seconds": round(outcome.cpu_seconds, 3),
            "wall_seconds": round(outcome.wall_seconds, 3),
            "max_rss_mb": round(outcome.max_rss_mb, 1),
        }
    return Ending(RunStatus(outcome.status), result, outcome.error, outcome.detail, sandbox)


def sweep(settings: Settings | None = None) -> tuple[list[int], list[int]]:
    """One pass of the stale-run sweep: (runs queued again, runs sent again)."""
    settings = settings or get_settings()
    with transaction() as db:
        requeued = service.sweep_stale_runs(db, settings.stale_after_seconds, settings.max_attempts)
    with transaction() as db:
        resent = service.resend_waiting_runs(db, settings.requeue_queued_after_seconds)
    return requeued, resent


def fan_out(evaluation_id: int) -> list[int]:
    """Make and send an evaluation's repetition runs."""
    with transaction() as db:
        return service.fan_out(db, evaluation_id)


def forget_connections() -> None:
    """Drop this process's database connections (after a fork)."""
    if sessions.cache_info().currsize:
        engine = sessions().kw["bind"]
        engine.dispose(close=False)
    sessions.cache_clear()

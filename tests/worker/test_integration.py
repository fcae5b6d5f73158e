"""Real worker processes on a real broker (the embedded one and Redis) and a real database.

Each test starts ``sasslab worker`` processes as a deployment would, sends runs through the
platform's own service functions, and watches the database: the only place results live.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from app.jobs import send
from app.models import Evaluation, Run
from app.rl.limits import limits_for
from app.rl.runs import RunRequest, stream
from app.runs import service
from tests.fixtures.cluster import QUICK_SWEEPS, SASSLAB, Cluster, Redis, children, cluster, wait_until
from tests.fixtures.runs import make_session

pytestmark = [
    pytest.mark.db,
    pytest.mark.integration,
    pytest.mark.skipif(shutil.which("bwrap") is None, reason="bubblewrap is not installed"),
]

ASSETS = Path(__file__).resolve().parents[2] / "study_assets"
SOCCER_QR = (ASSETS / "reference" / "soccer" / "qr_pbrs.py").read_text()


@pytest.fixture(params=["embedded", "redis"])
def broker(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Redis | None]:
    """No broker server (Kombu's filesystem transport), or a private Redis."""
    if request.param == "embedded":
        yield None
        return
    redis = Redis(tmp_path)
    redis.start()
    yield redis
    redis.stop()


@pytest.fixture
def group(
    tmp_path: Path, database_url: str, broker: Redis | None, monkeypatch: pytest.MonkeyPatch
) -> Iterator[Cluster]:
    with cluster(tmp_path, database_url, broker.url if broker else None, monkeypatch) as made:
        yield made


@pytest.fixture
def crashing(
    tmp_path: Path, database_url: str, broker: Redis | None, monkeypatch: pytest.MonkeyPatch
) -> Iterator[Cluster]:
    """A group whose sweeps take a silent run over after 4 s and resend a lost message after 8 s."""
    url = broker.url if broker else None
    with cluster(tmp_path, database_url, url, monkeypatch, **QUICK_SWEEPS) as made:
        yield made


def submit(group: Cluster, request: RunRequest, session_id: int | None = None) -> int:
    """Queue a test run as the web app will; its id."""
    limits = limits_for(request.domain, request.procedure).as_dict()
    with group.sessions() as db, db.begin():
        run = service.create_test_run(db, request, limits, session_id)
        db.flush()
        return run.id


def expected_scores(request: RunRequest) -> list[float]:
    """The run's scores computed in this process, without a sandbox."""
    return [r["score"] for r in stream(request) if r["type"] == "batch"]


def assert_complete(run: Run, points: int, batch_games: int) -> None:
    """Succeeded, with every batch of one repetition exactly once, in order."""
    assert run.status == "succeeded", (run.error_kind, run.error_message, run.error_detail)
    assert [(b.repetition, b.index, b.games) for b in run.batches] == [
        (0, i, (i + 1) * batch_games) for i in range(points)
    ]
    assert run.result is not None and run.result["curves"] == [[b.score for b in run.batches]]


def running_with_batches(group: Cluster, run_id: int, count: int) -> Run:
    return wait_until(
        lambda: (run := group.run(run_id)).status == "running" and len(run.batches) >= count and run,
        120,
        lambda: group.explain([run_id], "never got going"),
    )


def pool_pid(run: Run) -> int:
    assert run.worker is not None
    return int(run.worker.rsplit(":", 1)[1])


def test_twenty_runs_on_two_workers_all_finish_complete(group: Cluster) -> None:
    group.start_worker()
    group.start_worker()
    # A long run holds one worker (one unacknowledged message each), so the other must take
    # the queue: left to the race, a quicker worker may drain twenty short runs on its own.
    long_id = submit(group, RunRequest("pursuit-v1", "Q", seed=7))
    busy = running_with_batches(group, long_id, 1)
    requests = [
        RunRequest("soccer-v1", "QR" if seed % 2 else "Q", source=SOCCER_QR if seed % 2 else None, seed=seed)
        for seed in range(20)
    ]
    ids = [submit(group, request) for request in requests]
    runs = group.wait_finished(ids, 240)
    for run in runs:
        assert_complete(run, 20, 50)
        assert run.attempt == 1 and run.sandbox and run.sandbox.startswith("bubblewrap")
    assert_complete(group.wait_finished([long_id], 240)[0], 1000, 100)
    others = {run.worker for run in runs} - {busy.worker}
    assert others, group.explain(ids, f"all ran on the busy worker {busy.worker}")
    for request, run in list(zip(requests, runs, strict=True))[:2]:
        assert [b.score for b in run.batches] == expected_scores(request)


def test_batches_are_stored_as_the_run_goes_not_at_its_end(group: Cluster) -> None:
    # How soon is a benchmark's question (sasslab bench --latency); this is that they stream.
    group.start_worker()
    run_id = submit(group, RunRequest("pursuit-v1", "Q", seed=3))
    midway = running_with_batches(group, run_id, 10)
    assert len(midway.batches) < 1000
    run = group.wait_finished([run_id], 240)[0]
    assert_complete(run, 1000, 100)
    assert [b.score for b in run.batches][: len(midway.batches)] == [b.score for b in midway.batches]
    assert all(b.emitted_at <= b.stored_at for b in run.batches)


def test_kill_9_of_the_pool_process_mid_run_redoes_the_run(crashing: Cluster) -> None:
    group = crashing
    group.start_worker()
    group.start_worker()
    run_id = submit(group, RunRequest("pursuit-v1", "Q", seed=5))
    victim = pool_pid(running_with_batches(group, run_id, 5))
    os.kill(victim, 9)
    run = group.wait_finished([run_id], 240)[0]
    assert_complete(run, 1000, 100)
    assert run.attempt == 2 and pool_pid(run) != victim


def test_kill_9_of_a_whole_worker_is_redone_by_another(crashing: Cluster) -> None:
    group = crashing
    first = group.start_worker()
    run_id = submit(group, RunRequest("pursuit-v1", "Q", seed=6))
    running_with_batches(group, run_id, 5)
    group.kill_worker(first)
    group.start_worker()
    run = group.wait_finished([run_id], 240)[0]
    assert_complete(run, 1000, 100)
    assert run.attempt == 2


@pytest.mark.parametrize("broker", ["embedded"], indirect=True)
def test_a_run_whose_every_attempt_dies_fails_with_a_reason(
    tmp_path: Path, database_url: str, broker: None, monkeypatch: Any
) -> None:
    with cluster(tmp_path, database_url, None, monkeypatch, MAX_ATTEMPTS="1", **QUICK_SWEEPS) as group:
        first = group.start_worker()
        run_id = submit(group, RunRequest("pursuit-v1", "Q", seed=7))
        running_with_batches(group, run_id, 3)
        group.kill_worker(first)
        group.start_worker()
        run = group.wait_finished([run_id], 120)[0]
    assert run.status == "failed" and run.error_kind == "internal"
    assert "interrupted by a worker failure" in (run.error_message or "")
    assert run.worker is not None and run.worker in (run.error_detail or "")


@pytest.mark.parametrize("broker", ["redis"], indirect=True)
def test_a_redis_restart_during_a_run_is_survived(crashing: Cluster, broker: Redis) -> None:
    group = crashing
    group.start_worker()
    running = submit(group, RunRequest("pursuit-v1", "Q", seed=8))
    waiting = submit(group, RunRequest("soccer-v1", "Q", seed=8))
    running_with_batches(group, running, 3)
    broker.stop()  # with nothing on disk, the waiting run's message is gone
    time.sleep(1)
    broker.start()
    first, second = group.wait_finished([running, waiting], 240)
    assert_complete(first, 1000, 100)
    assert_complete(second, 20, 50)


def test_cancel_kills_the_child_at_once(group: Cluster) -> None:
    group.start_worker()
    run_id = submit(group, RunRequest("pursuit-v1", "Q", seed=9))
    pool = pool_pid(running_with_batches(group, run_id, 2))
    jails = children(pool)
    assert jails, "the sandbox child runs under the pool process"
    with group.sessions() as db, db.begin():
        service.request_cancel(db, run_id)
    asked = time.monotonic()
    run = group.wait_finished([run_id], 10)[0]
    assert time.monotonic() - asked < 1.5
    assert run.status == "cancelled" and len(run.batches) < 1000
    wait_until(lambda: not any(Path(f"/proc/{pid}").exists() for pid in jails), 2, "child lives on")


def test_a_new_test_run_cancels_the_sessions_active_one(group: Cluster) -> None:
    group.start_worker()
    with group.sessions() as db, db.begin():
        session_id = make_session(db)
    old = submit(group, RunRequest("pursuit-v1", "Q", seed=10), session_id=session_id)
    running_with_batches(group, old, 1)
    new = submit(group, RunRequest("soccer-v1", "Q", seed=10), session_id=session_id)
    old_run, new_run = group.wait_finished([old, new], 120)
    assert old_run.status == "cancelled"
    assert_complete(new_run, 20, 50)


def test_a_redelivered_run_does_not_write_twice(group: Cluster) -> None:
    group.start_worker()
    run_id = submit(group, RunRequest("soccer-v1", "QR", source=SOCCER_QR, seed=11))
    before = group.wait_finished([run_id], 120)[0]
    send(service.run_job(before))
    send(service.run_job(before))
    time.sleep(3)
    after = group.run(run_id)
    assert (after.attempt, after.finished_at, len(after.batches)) == (1, before.finished_at, 20)


def test_an_evaluation_fans_out_and_aggregates_its_repetitions(group: Cluster) -> None:
    group.start_worker()
    group.start_worker()
    request = RunRequest("soccer-v1", "QR", source=SOCCER_QR, procedure="evaluate", seed=12, repetitions=4)
    with group.sessions() as db, db.begin():
        limits = limits_for("soccer-v1", "evaluate").as_dict()
        evaluation_id = service.create_evaluation(db, request, limits).id

    def finished() -> Evaluation | None:
        with group.sessions() as db:
            found = db.get(Evaluation, evaluation_id)
            return found if found is not None and found.status != "running" else None

    evaluation = wait_until(finished, 240, "evaluation did not finish", every=0.5)
    assert evaluation.status == "succeeded", evaluation.error_message
    whole = next(r for r in stream(request) if r["type"] == "result")
    result = evaluation.result or {}
    assert result["repetitions_succeeded"] == 4
    assert result["mean_curve"] == pytest.approx([b["score"] for b in whole["batches"]], rel=1e-12)
    assert result["stderr_curve"] == pytest.approx([b["stderr"] for b in whole["batches"]], rel=1e-9)
    assert result["average"] == pytest.approx(whole["average"], rel=1e-12)


@pytest.mark.parametrize("broker", ["embedded"], indirect=True)
def test_without_bubblewrap_a_worker_starts_only_when_allowed_and_runs_record_it(
    tmp_path: Path, database_url: str, broker: None, monkeypatch: Any
) -> None:
    no_bwrap = tmp_path / "bin"
    no_bwrap.mkdir()
    with cluster(tmp_path, database_url, None, monkeypatch) as group:
        group.env["PATH"] = str(no_bwrap)
        refused = subprocess.run(
            [SASSLAB, "worker"], env=group.env, capture_output=True, text=True, timeout=120, check=False
        )
        assert refused.returncode != 0
        assert "SASSLAB_DEV_ALLOW_UNSANDBOXED" in refused.stderr + refused.stdout
        group.env["SASSLAB_DEV_ALLOW_UNSANDBOXED"] = "1"
        group.start_worker()
        run = group.wait_finished([submit(group, RunRequest("soccer-v1", "Q", seed=13))], 120)[0]
    assert_complete(run, 20, 50)
    assert run.sandbox is not None and "SASSLAB_DEV_ALLOW_UNSANDBOXED" in run.sandbox

"""The deadline scheduler's lease: one holder among processes and apps, taken over when it ends."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from app.core.db import make_engine, make_session_factory
from app.core.leader import ADVISORY_KEY, AdvisoryLease, FileLease, SoleLease, scheduler_lease
from app.main import create_app
from tests.fixtures.web import web_settings

HOLD_IN_CHILD = """
import sys, time
from app.core.leader import scheduler_lease
lease = scheduler_lease(sys.argv[1])
assert lease.hold(), "the child could not take the free lease"
print("held", flush=True)
time.sleep(600)
"""


def wait_until(condition, seconds: float = 10.0) -> bool:  # type: ignore[no-untyped-def]
    """Poll ``condition`` until it is true or ``seconds`` pass."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return False


def test_the_lease_follows_the_database_backend(tmp_path: Path) -> None:
    assert isinstance(scheduler_lease(f"sqlite:///{tmp_path / 'a.db'}"), FileLease)
    assert isinstance(scheduler_lease("sqlite://"), SoleLease)
    assert isinstance(scheduler_lease("sqlite:///file:shared?mode=memory&uri=true"), SoleLease)
    lease = scheduler_lease("postgresql+psycopg://nobody@127.0.0.1:1/none")
    assert isinstance(lease, AdvisoryLease) and lease.key == ADVISORY_KEY
    lease.release()


@pytest.mark.db
def test_one_holder_at_a_time_and_the_next_takes_over(database_url: str) -> None:
    first, second = scheduler_lease(database_url), scheduler_lease(database_url)
    try:
        assert first.hold() and first.hold(), "a holder keeps its lease"
        assert not second.hold(), "a second process must wait"
        first.release()
        assert second.hold(), "the lease is taken once released"
        assert not first.hold()
    finally:
        first.release()
        second.release()


@pytest.mark.db
def test_a_killed_holder_process_frees_the_lease(database_url: str) -> None:
    child = subprocess.Popen(
        [sys.executable, "-c", HOLD_IN_CHILD, database_url], stdout=subprocess.PIPE, text=True
    )
    lease = scheduler_lease(database_url)
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "held"
        assert not lease.hold(), "another process holds it"
        child.kill()
        child.wait()
        assert wait_until(lease.hold), "the lease outlived its killed holder"
    finally:
        child.kill()
        lease.release()


@pytest.mark.db
def test_a_holder_whose_connection_drops_loses_the_lease(database_url: str) -> None:
    if make_url(database_url).get_backend_name() != "postgresql":
        pytest.skip("a connection of its own holds the lease on PostgreSQL only")
    holder, other = scheduler_lease(database_url), scheduler_lease(database_url)
    admin = create_engine(database_url)
    try:
        assert holder.hold()
        with admin.begin() as connection:
            connection.execute(
                text(
                    "SELECT pg_terminate_backend(pid) FROM pg_locks "
                    "WHERE locktype = 'advisory' AND granted AND database = "
                    "(SELECT oid FROM pg_database WHERE datname = current_database())"
                )
            )
        assert wait_until(other.hold), "the server ended the holder's session, and its lock"
        assert not holder.hold(), "the old holder notices it lost the lease"
    finally:
        holder.release()
        other.release()
        admin.dispose()


@pytest.mark.db
def test_of_two_apps_on_one_database_one_sweeps(tmp_path: Path, database_url: str) -> None:
    from app.core.db import upgrade

    upgrade(database_url)
    engines = [make_engine(database_url) for _ in range(2)]
    apps = [
        create_app(
            web_settings(str(tmp_path / f"data{i}"), DEADLINE_SWEEP_SECONDS=0.1), make_session_factory(e)
        )
        for i, e in enumerate(engines)
    ]
    try:
        with TestClient(apps[0]):
            assert wait_until(lambda: apps[0].state.scheduler_lease.hold())
            with TestClient(apps[1]):
                time.sleep(0.3)  # several sweep periods
                assert not apps[1].state.scheduler_lease.hold(), "the second app's scheduler stands by"
            with TestClient(apps[1]):
                assert not apps[1].state.scheduler_lease.hold()
        with TestClient(apps[1]):
            assert wait_until(lambda: apps[1].state.scheduler_lease.hold()), "it takes over once alone"
    finally:
        for engine in engines:
            engine.dispose()

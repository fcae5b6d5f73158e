"""`sasslab web` in several processes is one platform: one scheduler, one set of limits, one key."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from app.core.db import upgrade
from app.core.leader import FileLease
from tests.fixtures.cluster import Redis, free_port

pytestmark = pytest.mark.integration
PROCESSES = 2
LIMIT = 3
CSRF = re.compile(r'<meta name="csrf-token" content="([^"]+)"')


@pytest.fixture
def served(tmp_path: Path) -> Iterator[tuple[str, Path]]:
    """`sasslab web --workers 2` on an SQLite file and a private Redis; its address and database."""
    database = tmp_path / "data" / "sasslab.db"
    database.parent.mkdir(mode=0o700)
    upgrade(f"sqlite:///{database}")
    redis = Redis(tmp_path)
    redis.start()
    port = free_port()
    env = {
        **{k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "SASSLAB_SECRET_KEY")},
        "SASSLAB_DATA_DIR": str(database.parent),
        "REDIS_URL": redis.url,
        "JOINS_PER_MINUTE": str(LIMIT),
        "DEADLINE_SWEEP_SECONDS": "0.2",
    }
    command = [sys.executable, "-c", "from app.cli import main; main()", "web"]
    server = subprocess.Popen(
        [*command, f"--port={port}", f"--workers={PROCESSES}", "--log-level=warning"],
        env=env,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{base}/healthz").status_code == 200:
                    break
            except httpx.TransportError:
                time.sleep(0.2)
        yield base, database
    finally:
        os.killpg(server.pid, 15)
        server.wait(30)
        redis.stop()


def test_the_processes_share_limits_key_and_one_scheduler(served: tuple[str, Path]) -> None:
    base, database = served
    # A new connection for every request, so the kernel hands them to either process.
    client = httpx.Client(base_url=base, limits=httpx.Limits(max_keepalive_connections=0))
    statuses = []
    for attempt in range(LIMIT + 5):
        page = client.get("/researcher/login")
        token = CSRF.search(page.text)
        assert token, "the login page carries a CSRF token"
        answer = client.post(
            "/researcher/login",
            data={"csrf_token": token.group(1), "username": "nobody", "password": f"guess {attempt}"},
        )
        statuses.append(answer.status_code)
    # Any process accepts the other's CSRF token (one secret key), and the failures are counted
    # together: per-process counts would allow up to LIMIT failures in each process.
    assert statuses == [400] * LIMIT + [429] * 5, statuses

    lease = FileLease(f"{database}.scheduler-lock")
    assert not lease.hold(), "one of the web processes holds the scheduler's lease"

"""Real workers, brokers and databases for integration tests: processes started and stopped by the tests."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.core.config import get_settings
from app.core.db import make_engine, make_session_factory, upgrade
from app.jobs import sender
from app.models import Run
from app.models.run import RunStatus

SASSLAB = str(Path(sys.executable).with_name("sasslab"))
FINISHED = {RunStatus.SUCCEEDED, RunStatus.FAILED, RunStatus.CANCELLED}


def free_port() -> int:
    """A TCP port nobody listens on now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@dataclass
class Redis:
    """A private redis-server that keeps nothing on disk, as the production default here."""

    folder: Path
    port: int = field(default_factory=free_port)
    process: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        command = [
            shutil.which("redis-server") or "redis-server",
            "--port",
            str(self.port),
            "--bind",
            "127.0.0.1",
            "--save",
            "",
            "--appendonly",
            "no",
            "--dir",
            str(self.folder),
        ]
        self.process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wait_until(self._answers, 10, "redis-server did not start")

    def stop(self) -> None:
        if self.process is not None:
            self.process.kill()
            self.process.wait()
            self.process = None

    def _answers(self) -> bool:
        try:
            with socket.create_connection(("127.0.0.1", self.port), timeout=0.5) as conn:
                conn.sendall(b"PING\r\n")
                return conn.recv(16).startswith(b"+PONG")
        except OSError:
            return False


def wait_until(condition: Callable[[], Any], timeout: float, message: str, every: float = 0.1) -> Any:
    """Poll ``condition`` until it is truthy; AssertionError with ``message`` after ``timeout``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(message)


@dataclass
class Cluster:
    """Settings shared by the test (which sends runs) and its worker processes."""

    env: dict[str, str]
    folder: Path
    sessions: sessionmaker[Session]
    workers: list[subprocess.Popen[bytes]] = field(default_factory=list)

    def start_worker(self, concurrency: int = 1) -> subprocess.Popen[bytes]:
        """A real ``sasslab worker`` process, once it is ready to take runs."""
        log = self.folder / f"worker-{len(self.workers)}.log"
        process = subprocess.Popen(
            [SASSLAB, "worker", "--concurrency", str(concurrency)],
            env=self.env,
            stdout=log.open("wb"),
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.workers.append(process)
        wait_until(
            lambda: b" ready." in log.read_bytes() or process.poll() is not None,
            240,
            f"worker did not start: {log}",
        )
        assert process.poll() is None, log.read_text()
        return process

    def kill_worker(self, process: subprocess.Popen[bytes]) -> None:
        """kill -9 of a worker and its pool processes."""
        with_children = [process.pid, *children(process.pid)]
        for pid in with_children:
            with suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        process.wait()

    def stop(self) -> None:
        for process in self.workers:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
        for process in self.workers:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()

    def run(self, run_id: int) -> Run:
        with self.sessions() as db:
            run = db.get(Run, run_id)
            assert run is not None
            run.batches  # noqa: B018 - loaded before the session closes
            return run

    def wait_finished(self, run_ids: list[int], timeout: float) -> list[Run]:
        def finished() -> list[Run] | None:
            with self.sessions() as db:
                runs = db.scalars(select(Run).where(Run.id.in_(run_ids)).order_by(Run.id)).all()
                if all(run.status in FINISHED for run in runs):
                    for run in runs:
                        run.batches  # noqa: B018
                    return list(runs)
            return None

        return wait_until(finished, timeout, f"runs {run_ids} did not finish", every=0.25)

    def logs(self) -> str:
        logs = sorted(self.folder.glob("worker-*.log"))
        return "\n".join(path.read_text(errors="replace")[-3000:] for path in logs)


def children(pid: int) -> list[int]:
    """The direct child processes of ``pid``."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


@contextmanager
def cluster(
    folder: Path, database_url: str, redis_url: str | None, monkeypatch: Any, **settings: str
) -> Iterator[Cluster]:
    """Settings for the test and its workers: a migrated database, a broker, quick sweeps."""
    upgrade(database_url)
    env = {key: value for key, value in os.environ.items() if key not in ("REDIS_URL", "DATABASE_URL")}
    env.update(
        {
            "SASSLAB_DATA_DIR": str(folder / "data"),
            "DATABASE_URL": database_url,
            "STALE_AFTER_SECONDS": "4",
            "REQUEUE_QUEUED_AFTER_SECONDS": "8",
            **settings,
        }
    )
    if redis_url:
        env["REDIS_URL"] = redis_url
    for key in ("SASSLAB_DATA_DIR", "DATABASE_URL", "REDIS_URL", *settings):
        if key in env:
            monkeypatch.setenv(key, env[key])
        else:
            monkeypatch.delenv(key, raising=False)
    get_settings.cache_clear()
    sender.cache_clear()
    engine = make_engine(database_url)
    group = Cluster(env, folder, make_session_factory(engine))
    try:
        yield group
    finally:
        group.stop()
        engine.dispose()
        get_settings.cache_clear()
        sender.cache_clear()

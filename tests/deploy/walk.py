"""The deployment's end-to-end check, run by deploy/compose-test (``make compose-test``).

It brings up docker-compose.yml with 2 web processes and 3 workers behind the TLS proxy,
walks a participant bot through an Experiment 2 session over HTTPS with real runs, kills the
worker container running another participant's run (the run is redone elsewhere), restarts
Redis while a run is in flight (the run ends, the rate limits' counts survive, a new run
works) and tears everything down. Every figure it prints goes in the closing summary.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
from sqlalchemy import create_engine, text

from app.core.db import PROJECT_ROOT
from tests.fixtures.submissions import good_source
from tests.fixtures.web import Bot

PROJECT = "sasslabtest"
PORTS = {
    "SASSLAB_HTTPS_PORT": "8443",
    "SASSLAB_HTTP_PORT": "8480",
    "SASSLAB_WEB_PORT": "8100",
    "SASSLAB_POSTGRES_PORT": "55432",
    "SASSLAB_REDIS_PORT": "56379",
}
WEB_PROCESSES, WORKERS = 2, 3
BASE = f"https://127.0.0.1:{PORTS['SASSLAB_HTTPS_PORT']}"
TLX = {
    f"tlx_{key}": "40" for key in ("mental", "physical", "temporal", "performance", "effort", "frustration")
}


@dataclass
class Stack:
    """The compose project under test: its command, environment and secrets."""

    secrets: Path
    compose: list[str]
    figures: dict[str, Any] = field(default_factory=dict)

    @property
    def env(self) -> dict[str, str]:
        return {
            **os.environ,
            **PORTS,
            "SASSLAB_SECRETS": str(self.secrets),
            "SASSLAB_SERVER_NAME": "localhost",
            "SASSLAB_WEB_PROCESSES": str(WEB_PROCESSES),
        }

    def run(self, *args: str, capture: bool = False, check: bool = True) -> str:
        """A compose command on the project."""
        command = [*self.compose, "-p", PROJECT, "-f", str(PROJECT_ROOT / "docker-compose.yml"), *args]
        done = subprocess.run(
            command, env=self.env, cwd=PROJECT_ROOT, text=True, capture_output=capture, check=False
        )
        if check and done.returncode != 0:
            raise RuntimeError(f"{' '.join(args)} failed ({done.returncode}): {done.stderr or ''}")
        return done.stdout or ""

    def sasslab(self, *args: str) -> str:
        """A `sasslab` command in the web service's container."""
        return self.run("exec", "-T", "web", "sasslab", *args, capture=True)

    def database_url(self) -> str:
        """The platform's database, as the host reaches it (loopback, the test's port)."""
        return (self.secrets / "DATABASE_URL").read_text().strip()

    def containers(self, service: str) -> list[str]:
        """The ids of a service's running containers."""
        return self.run("ps", "-q", service, capture=True).split()


def say(message: str) -> None:
    print(f"[compose-test] {message}", flush=True)


def wait_until(condition: Callable[[], Any], seconds: float, what: str, every: float = 1.0) -> Any:
    """Poll until ``condition`` gives something true; fail naming ``what``."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            value = condition()
        except Exception:
            value = None
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out after {seconds:.0f} s: {what}")


def compose_command() -> list[str]:
    """`docker compose` where the plugin is installed, else the standalone `docker-compose`."""
    plugin = subprocess.run(["docker", "compose", "version"], capture_output=True, check=False)
    return ["docker", "compose"] if plugin.returncode == 0 else ["docker-compose"]


@contextmanager
def stack_up(secrets: Path) -> Iterator[Stack]:
    """The stack built, up with its web processes and workers, and torn down afterwards."""
    stack = Stack(secrets, compose_command())
    subprocess.run(
        [str(PROJECT_ROOT / "deploy" / "make-secrets")],
        env={**stack.env, "SASSLAB_SECRETS": str(secrets)},
        check=True,
    )
    started = time.monotonic()
    stack.run("build")
    stack.figures["build_seconds"] = round(time.monotonic() - started, 1)
    try:
        started = time.monotonic()
        stack.run("up", "-d", "--scale", f"worker={WORKERS}")
        wait_until(lambda: httpx.get(f"{BASE}/healthz", verify=False).status_code == 200, 300, "the proxy")
        wait_until(lambda: beating_workers(stack) >= WORKERS, 300, f"{WORKERS} workers' heartbeats")
        stack.figures["up_seconds"] = round(time.monotonic() - started, 1)
        yield stack
    except BaseException:
        print(stack.run("logs", "--tail=80", capture=True, check=False), file=sys.stderr)
        raise
    finally:
        stack.run("down", "-v", "--remove-orphans", check=False)


def beating_workers(stack: Stack) -> int:
    """Workers whose heartbeat is fresh."""
    return int(
        query(stack, "SELECT count(*) FROM worker_heartbeats WHERE seen_at > now() - interval '20 seconds'")
    )


def query(stack: Stack, sql: str, **values: Any) -> Any:
    """One value from the platform's database."""
    engine = create_engine(stack.database_url())
    try:
        with engine.connect() as connection:
            return connection.scalar(text(sql), values)
    finally:
        engine.dispose()


def certificate(stack: Stack, folder: Path) -> Path:
    """The proxy's self-signed certificate, to verify the walk's TLS against."""
    path = folder / "cert.pem"
    path.write_text(stack.run("exec", "-T", "proxy", "cat", "/etc/sasslab-tls/cert.pem", capture=True))
    return path


def enrol(stack: Stack, count: int) -> list[dict[str, Any]]:
    """Experiment 2 loaded and ``count`` participants enrolled (their links, codes and orders)."""
    stack.sasslab("study", "load", "study_assets/studies/exp2-pursuit.toml")
    rows: list[dict[str, Any]] = json.loads(
        stack.sasslab("participants", "add", "exp2-pursuit", "--count", str(count), "--json")
    )
    return rows


def participant(cert: Path, link: str) -> Bot:
    """A bot over HTTPS through the proxy, past consent and demographics, on the editor."""
    client = httpx.Client(base_url=BASE, verify=str(cert), timeout=60)
    bot = Bot(client=client)
    bot.through_intake(httpx.URL(link).path)
    bot.submit("/s/tutorial")
    assert bot.path == "/s/editor", bot.path
    return bot


def start_run(bot: Bot, source: str, seq: int) -> int:
    answer = bot.api("POST", "/api/editor/run", {"source": source, "seq": seq})
    assert answer.status_code == 200, answer.text
    run_id: int = answer.json()["run_id"]
    return run_id


def source_for(row: dict[str, Any]) -> str:
    return good_source(row["group"], row["order"][0])


def walk_a_session(stack: Stack, cert: Path, row: dict[str, Any]) -> None:
    """Intake, a run whose curve streams live through the proxy, submit, TLX and Likert."""
    started = time.monotonic()
    bot = participant(cert, row["link"])
    source = source_for(row)
    assert bot.api("POST", "/api/editor/save", {"source": source, "seq": 1}).status_code == 200
    run_id = start_run(bot, source, 2)
    received = bot.run_events(run_id)
    batches = [data for name, data in received if name == "batch"]
    end = received[-1][1]
    assert end["status"] == "succeeded", end
    assert bot.api("POST", "/api/editor/submit", {"source": source, "seq": 3}).json()["redirect"] == "/s/tlx"
    bot.open("/s/")
    bot.submit("/s/tlx", TLX)
    assert bot.path == "/s/likert", bot.path
    bot.submit("/s/likert", {})
    assert bot.path == "/s/wait", bot.path
    stack.figures["walk"] = {
        "condition": row["order"][0],
        "batches_streamed": len(batches),
        "seconds": round(time.monotonic() - started, 1),
        "submitted": query(stack, "SELECT count(*) FROM submissions"),
    }
    say(f"the bot walked a {row['order'][0]} session: {stack.figures['walk']}")


def container_of(stack: Stack, worker: str) -> str:
    """The worker container whose PID namespace the run's worker name records."""
    namespace = int(worker.rpartition(":")[0].rpartition("/")[2])
    for container in stack.containers("worker"):
        pid = subprocess.run(
            ["docker", "inspect", "-f", "{{.State.Pid}}", container],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        if os.stat(f"/proc/{pid}/ns/pid").st_ino == namespace:
            return container
    raise AssertionError(f"no worker container runs {worker}")


def kill_a_worker_mid_run(stack: Stack, cert: Path, row: dict[str, Any]) -> None:
    """The container running a run is killed; the run is taken over and succeeds."""
    bot = participant(cert, row["link"])
    run_id = start_run(bot, source_for(row), 1)
    worker = wait_until(
        lambda: query(
            stack,
            "SELECT worker FROM runs WHERE id = :id AND status = 'running' AND "
            "EXISTS (SELECT 1 FROM run_batches WHERE run_id = :id)",
            id=run_id,
        ),
        120,
        "the run to start",
        every=0.2,
    )
    victim = container_of(stack, worker)
    killed_at = time.monotonic()
    subprocess.run(["docker", "kill", victim], capture_output=True, check=True)
    say(f"killed worker container {victim[:12]} running run {run_id}")
    end = bot.run_events(run_id)[-1][1]
    assert end["status"] == "succeeded", end
    attempt = query(stack, "SELECT attempt FROM runs WHERE id = :id", id=run_id)
    redone_by = query(stack, "SELECT worker FROM runs WHERE id = :id", id=run_id)
    assert attempt >= 2 and redone_by != worker, (attempt, redone_by, worker)
    stack.figures["kill"] = {
        "run": run_id,
        "attempt": attempt,
        "seconds_to_success_after_kill": round(time.monotonic() - killed_at, 1),
    }
    say(f"the run was redone on another worker: {stack.figures['kill']}")
    stack.run("up", "-d", "--no-recreate", "--scale", f"worker={WORKERS}")


def restart_redis_mid_run(stack: Stack, cert: Path, row: dict[str, Any]) -> None:
    """A run in flight across a Redis restart ends; the limits' counts and new runs survive it."""
    bot = participant(cert, row["link"])
    source = source_for(row)
    for seq in range(1, 4):
        assert bot.api("POST", "/api/editor/save", {"source": source, "seq": seq}).status_code == 200
    password = (stack.secrets / "redis_password").read_text().strip()

    def counted() -> int:
        """The saves counted against this participant in the limiter's window, as Redis keeps them."""
        redis_cli = ["exec", "-T", "-e", f"REDISCLI_AUTH={password}", "redis", "redis-cli"]
        redis_cli += ["-p", PORTS["SASSLAB_REDIS_PORT"]]
        pattern = f"sasslab:limits:*:save:*:participant:{participant_id}"
        keys = stack.run(*redis_cli, "--scan", "--pattern", pattern, capture=True).split()
        return sum(int(stack.run(*redis_cli, "ZCARD", key, capture=True)) for key in keys)

    run_id = start_run(bot, source, 4)
    participant_id = query(
        stack,
        "SELECT s.participant_id FROM runs r JOIN sessions s ON s.id = r.session_id WHERE r.id = :id",
        id=run_id,
    )
    before = counted()
    assert before == 3, before
    time.sleep(1.5)  # the append-only file is synced every second
    started = time.monotonic()
    stack.run("restart", "redis")
    saved = bot.api("POST", "/api/editor/save", {"source": source, "seq": 5})
    assert saved.status_code == 200, saved.text
    end = bot.run_events(run_id)[-1][1]
    assert end["status"] == "succeeded", end
    # The earlier saves must still be counted (the one made during the restart may have been
    # counted in its process, if Redis was still loading).
    wait_until(lambda: counted() >= before, 30, "the limiter's counts after the restart")
    after_restart = start_run(bot, source, 6)
    assert bot.run_events(after_restart)[-1][1]["status"] == "succeeded"
    stack.figures["redis_restart"] = {
        "run_in_flight": "succeeded",
        "saves_counted_before": before,
        "saves_counted_after": counted(),
        "new_run_after_restart": "succeeded",
        "seconds": round(time.monotonic() - started, 1),
    }
    say(f"Redis restarted, nothing lost: {stack.figures['redis_restart']}")


def scheduler_runs_once(stack: Stack) -> None:
    """Of the web processes, exactly one holds the deadline scheduler's lease."""
    holders = query(stack, "SELECT count(*) FROM pg_locks WHERE locktype = 'advisory' AND granted")
    # uvicorn's web processes are spawned by multiprocessing (beside its resource tracker);
    # the check's own command line names spawn_main too.
    children_of_the_server = (
        "import os; print(sum(b'spawn_main' in open(f'/proc/{p}/cmdline', 'rb').read() "
        "for p in os.listdir('/proc') if p.isdigit() and int(p) != os.getpid()))"
    )
    processes = stack.run("exec", "-T", "web", "python3", "-c", children_of_the_server, capture=True)
    assert int(processes) == WEB_PROCESSES, processes
    assert holders == 1, holders
    stack.figures["scheduler_lease_holders"] = holders
    stack.figures["web_processes"] = int(processes)


def main() -> None:
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/sasslab-compose-test")
    folder.mkdir(parents=True, exist_ok=True)
    with stack_up(folder / "secrets") as stack:
        say(f"built in {stack.figures['build_seconds']} s, up and healthy in {stack.figures['up_seconds']} s")
        cert = certificate(stack, folder)
        rows = enrol(stack, 6)
        scheduler_runs_once(stack)
        walker, *others = rows
        # The kill needs a run that lasts a while: QA or QS, not the quick QR.
        slow = next(row for row in others if row["order"][0] != "QR")
        walk_a_session(stack, cert, walker)
        kill_a_worker_mid_run(stack, cert, slow)
        restart_redis_mid_run(stack, cert, next(row for row in others if row is not slow))
    print(json.dumps(stack.figures, indent=2))
    say("passed")


if __name__ == "__main__":
    main()

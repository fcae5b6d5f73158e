"""Autosave latency with a roomful of participants in the editor at once, on the real platform.

``sasslab bench --load [--participants 30] [--seconds 60] [--database-url URL]`` starts
``sasslab serve`` (web app, deadline scheduler and a sandboxed worker) on a fresh database
(SQLite in a temporary folder, or a new database on the given PostgreSQL server, dropped
afterwards), walks N simulated participants through the demo study into the editor, and lets
each one autosave every 2 s and start a test run every 20 s, following its live curve, as the
editor page does. It reports the autosave latency they saw, the errors, and what became of
the runs.

``--hostile`` makes one of the participants a hostile client and measures twice on the same
platform: first with it idle, then with it firing bursts of parallel requests and holding
many live-curve streams open; the honest participants' autosave latency is reported for both.
``--split`` runs the web app and the worker as separate processes on separate cores (``taskset``),
the worker at its usual priority: what web and worker hosts of their own would give.
"""

from __future__ import annotations

import asyncio
import json
import math
import os
import random
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import AsyncIterator, Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
from rich.console import Console
from rich.table import Table
from sqlalchemy.engine import make_url

from app.core.config import Settings
from app.core.db import make_engine, make_session_factory, scratch_database
from app.participation.service import enrol
from app.serve import DEMO_SLUG, prepare
from app.studies.service import latest_version

Log = Callable[[Any], None]
SAVE_EVERY = 2.0
"""Seconds between a participant's autosaves (the editor saves a few seconds after typing)."""
RUN_EVERY = 20.0
"""Seconds between a participant's test runs."""
MAX_SECONDS = 540
"""The demo study's sessions last 10 minutes; a longer window would end in auto-submissions."""
TARGET_P95_MS = 100.0
STARTUP_SECONDS = 600.0
"""A worker with a cold compile cache on a busy machine takes minutes to be ready."""
STOP_SECONDS = 60.0
HOSTILE_BURST = 60
"""Parallel requests in each of the hostile client's bursts."""
HOSTILE_STREAMS = 20
"""Live-curve streams the hostile client tries to hold open."""
HOSTILE_PAUSE = 0.5
"""Seconds between its bursts."""
WORKER_READY = "compile cache ready"
"""What ``sasslab worker`` prints once it takes runs: measuring starts after it."""
CSRF = re.compile(r'<meta name="csrf-token" content="([^"]+)"')
EDITOR_DATA = re.compile(r'<script id="editor-data" type="application/json">(.*?)</script>', re.S)
console = Console(stderr=True)


@dataclass
class Tally:
    """What all participants measured (one event loop, so no locks)."""

    saves: int = 0
    save_ms: list[float] = field(default_factory=list)
    """Every autosave's wait, failed ones too: a timed-out save kept its participant waiting."""
    run_start_ms: list[float] = field(default_factory=list)
    errors: Counter[str] = field(default_factory=Counter)
    runs_started: int = 0
    outcomes: Counter[str] = field(default_factory=Counter)
    points: int = 0
    hostile: Counter[str] = field(default_factory=Counter)
    """The hostile client's answers by status (its refusals are the point, not errors)."""


@dataclass
class Participant:
    """One simulated browser in the editor: its cookie jar, CSRF token and code."""

    client: httpx.AsyncClient
    csrf: str
    template: str
    seq: int = 0
    following: set[asyncio.Task[None]] = field(default_factory=set)
    # One save or run request at a time, in the order of their seq, as the editor page
    # sends them (it flushes its save before a run): otherwise a save could overtake an
    # older run, which the platform refuses as "another tab saved newer code" (409).
    sending: asyncio.Lock = field(default_factory=asyncio.Lock)

    def next_code(self) -> dict[str, Any]:
        """The next save's body: the template with a changed last line, and a higher seq."""
        self.seq += 1
        return {"source": f"{self.template}\n# edit {self.seq}\n", "seq": self.seq}


def run_load_benchmark(
    participants: int = 30,
    seconds: int = 60,
    database_url: str | None = None,
    log: Log = console.print,
    hostile: bool = False,
    split: bool = False,
) -> dict[str, Any]:
    """Start the platform on a fresh database, load it with participants, report the figures."""
    phases = 2 if hostile else 1
    if not 1 <= seconds * phases <= MAX_SECONDS:
        raise ValueError(f"--seconds (twice with --hostile) must be between 1 and {MAX_SECONDS} in all")
    with (
        exit_on_sigterm(),
        tempfile.TemporaryDirectory(prefix="sasslab-load-") as folder,
        scratch_database(database_url, Path(folder), "sasslab_load") as url,
    ):
        port = free_port()
        env = platform_environment(Path(folder), url if database_url else None, port)
        tokens = prepare_participants(env, participants)
        with running_platform(env, port, Path(folder) / "serve.log", log, split):
            log(f"{participants} participants join and open the editor")
            tallies = asyncio.run(simulate(env["SASSLAB_BASE_URL"], tokens, seconds, log, hostile))
    backend = make_url(url).get_backend_name()
    figures = summary(tallies[-1], participants, seconds, backend)
    if hostile:
        figures["honest_autosave_ms"] = {
            "without_hostile": latencies(tallies[0]),
            "with_hostile": latencies(tallies[1]),
        }
        figures["errors_without_hostile"] = dict(tallies[0].errors)
        figures["hostile_answers"] = dict(tallies[1].hostile)
        calm, loud = tallies[0], tallies[1]
        calm_p95, loud_p95 = percentile(calm.save_ms, 95), percentile(loud.save_ms, 95)
        figures["hostile_p95_ratio"] = round(loud_p95 / calm_p95, 2) if calm_p95 and loud_p95 else None
    figures["split"] = split
    # How busy the machine was: this run's two sandboxed runs and web app are part of it; much
    # more means other work competed for the cores.
    figures["load_average"] = round(os.getloadavg()[0], 2)
    log(figures_table(figures))
    return figures


def latencies(tally: Tally) -> dict[str, float | None]:
    """The autosaves' p50, p95, p99 and max."""
    return {
        "p50": percentile(tally.save_ms, 50),
        "p95": percentile(tally.save_ms, 95),
        "p99": percentile(tally.save_ms, 99),
        "max": max(tally.save_ms, default=None),
    }


def free_port() -> int:
    """A TCP port nobody listens on now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def platform_environment(folder: Path, database_url: str | None, port: int) -> dict[str, str]:
    """The variables the platform runs with: its own data folder, and limits no participant hits."""
    env = {key: value for key, value in os.environ.items() if key not in ("DATABASE_URL", "REDIS_URL")}
    # The embedded broker, as `sasslab serve` runs by default; a REDIS_URL in the caller's
    # environment would send the runs to some other worker.
    env.update(
        {
            "SASSLAB_DATA_DIR": str(folder / "data"),
            "SASSLAB_BASE_URL": f"http://127.0.0.1:{port}",
            "RUNS_PER_MINUTE": "1000",
            "SAVES_PER_MINUTE": "10000",
        }
    )
    if database_url is not None:
        env["DATABASE_URL"] = database_url
    return env


def settings_from(env: dict[str, str]) -> Settings:
    """The settings the platform will read from ``env``."""
    names = ("SASSLAB_DATA_DIR", "SASSLAB_BASE_URL", "RUNS_PER_MINUTE", "SAVES_PER_MINUTE", "DATABASE_URL")
    return Settings.model_validate({name: env[name] for name in names if name in env})


def prepare_participants(env: dict[str, str], count: int) -> list[str]:
    """Migrate, load the studies, and enrol ``count`` participants in the demo; their link tokens."""
    settings = settings_from(env)
    prepare(settings)
    engine = make_engine(settings.effective_database_url)
    try:
        with make_session_factory(engine)() as db, db.begin():
            version = latest_version(db, DEMO_SLUG)
            if version is None:
                raise RuntimeError("the demo study did not load")
            return [enrolment.token for enrolment in enrol(db, version, count)]
    finally:
        engine.dispose()


@contextmanager
def exit_on_sigterm() -> Iterator[None]:
    """Let SIGTERM (a CI timeout, `kill`) unwind like Ctrl+C, so the server is stopped too."""
    previous = signal.signal(signal.SIGTERM, exit_now)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def exit_now(signum: int, _frame: Any) -> None:
    """Raise SystemExit with the shell's code for death by that signal."""
    sys.exit(128 + signum)


SASSLAB = [sys.executable, "-c", "from app.cli import main; main()"]


@contextmanager
def running_platform(
    env: dict[str, str], port: int, log_path: Path, log: Log, split: bool = False
) -> Iterator[None]:
    """`sasslab serve` on ``port`` until the block ends, however it ends; with ``split``, the web
    app alone on the first core and a `sasslab worker` on the second."""
    serve = [*SASSLAB, "serve", "--host", "127.0.0.1", "--port", str(port), "--concurrency", "2"]
    if split:
        serve = ["taskset", "-c", "0", *serve, "--no-worker"]
    log(f"starting sasslab serve on port {port} (log: {log_path})")
    started = time.monotonic()
    with log_path.open("wb") as output:
        # Its own process group: Ctrl+C reaches only this process, which then stops the web
        # app, the worker and the worker's children together.
        process = subprocess.Popen(
            serve, env=env, stdout=output, stderr=subprocess.STDOUT, start_new_session=True
        )
        worker = None
        if split:
            worker_command = [
                "taskset",
                "-c",
                "1",
                *SASSLAB,
                "worker",
                "--concurrency=2",
                "--loglevel=warning",
            ]
            worker = subprocess.Popen(
                worker_command, env=env, stdout=output, stderr=subprocess.STDOUT, start_new_session=True
            )
        try:
            wait_until_ready(process, env["SASSLAB_BASE_URL"], log_path)
            log(f"platform ready in {time.monotonic() - started:.1f} s")
            yield
        finally:
            if worker is not None:
                stop_process_group(worker)
            stop_process_group(process)


def wait_until_ready(process: subprocess.Popen[bytes], base_url: str, log_path: Path) -> None:
    """Return once the web app answers and the worker takes runs; RuntimeError if it dies first."""
    deadline = time.monotonic() + STARTUP_SECONDS
    while not (answers(base_url) and WORKER_READY in log_path.read_text(errors="replace")):
        if process.poll() is not None:
            raise RuntimeError(f"sasslab serve exited with {process.returncode}:\n{tail(log_path)}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"sasslab serve not ready after {STARTUP_SECONDS:.0f} s:\n{tail(log_path)}")
        time.sleep(0.2)


def answers(base_url: str) -> bool:
    """True once GET / gets any HTTP answer."""
    try:
        httpx.get(f"{base_url}/", timeout=2)
    except httpx.HTTPError:
        return False
    return True


def tail(path: Path, lines: int = 30) -> str:
    """The end of a log file."""
    return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])


def stop_process_group(process: subprocess.Popen[bytes]) -> None:
    """SIGTERM the server's process group, wait for it, then SIGKILL whatever is left of it and
    of its worker, which runs in a process group of its own."""
    below = descendants(process.pid)
    with suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGTERM)
    with suppress(subprocess.TimeoutExpired):
        process.wait(timeout=STOP_SECONDS)
    with suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    # A worker outliving a killed server still writes to the data folder about to be removed.
    deadline = time.monotonic() + STOP_SECONDS
    while any(map(alive, below)) and time.monotonic() < deadline:
        time.sleep(0.2)
    for pid in filter(alive, below):
        with suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def descendants(pid: int) -> list[int]:
    """Every process below ``pid``, from /proc."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            with suppress(OSError, IndexError, ValueError):
                parent = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
                children.setdefault(parent, []).append(int(entry.name))
    found: list[int] = []
    waiting = [pid]
    while waiting:
        below = children.get(waiting.pop(), [])
        found += below
        waiting += below
    return found


def alive(pid: int) -> bool:
    """True while the process exists and is not a zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


ENTERING_AT_ONCE = 10
"""Participants joining at the same moment (below the anonymous per-address bound of 20)."""


async def simulate(
    base_url: str, tokens: list[str], seconds: float, log: Log, hostile: bool = False
) -> list[Tally]:
    """Every participant enters the editor, then all of them work in it for ``seconds``; with
    ``hostile``, twice: the last participant idle, then attacking. A tally per phase."""
    clients = [httpx.AsyncClient(base_url=base_url, timeout=30) for _ in tokens]
    try:
        # All of them come from one address, like a lab behind one router: before they sign in, the
        # address's bound on open requests (ADDRESS_REQUESTS_IN_FLIGHT) is theirs to share.
        door = asyncio.Semaphore(ENTERING_AT_ONCE)
        editors = await asyncio.gather(
            *(enter_editor(c, t, door) for c, t in zip(clients, tokens, strict=True))
        )
        honest, attacker = (editors[:-1], editors[-1]) if hostile and len(editors) > 1 else (editors, None)
        tallies = []
        for active in (False, True) if attacker else (False,):
            log(f"measuring for {seconds:.0f} s" + (" with the hostile client" if active else ""))
            tally = Tally()
            until = asyncio.get_running_loop().time() + seconds
            work_done = [work(editor, tally, until) for editor in honest]
            if active and attacker is not None:
                work_done.append(attack(base_url, attacker, tally, until))
            await asyncio.gather(*work_done)
            await stop_following(editors)
            tallies.append(tally)
    finally:
        await asyncio.gather(*(client.aclose() for client in clients))
    return tallies


async def attack(base_url: str, editor: Participant, tally: Tally, until: float) -> None:
    """The hostile client: many live-curve streams held open, and bursts of parallel requests."""
    loop = asyncio.get_running_loop()
    started = await post_json(editor, "/api/editor/run", editor.next_code(), tally, "hostile run")
    run_id = (started or {}).get("run_id")
    limits = httpx.Limits(max_connections=HOSTILE_BURST + HOSTILE_STREAMS)
    async with httpx.AsyncClient(
        base_url=base_url, cookies=editor.client.cookies, timeout=30, limits=limits
    ) as client:
        streams = [
            asyncio.create_task(hold_stream(client, run_id, tally, until)) for _ in range(HOSTILE_STREAMS)
        ]
        while loop.time() < until:
            answers = await asyncio.gather(
                *(client.get("/api/editor/state") for _ in range(HOSTILE_BURST)), return_exceptions=True
            )
            for answer in answers:
                tally.hostile[
                    str(answer.status_code) if isinstance(answer, httpx.Response) else "failed"
                ] += 1
            await asyncio.sleep(HOSTILE_PAUSE)
        for stream in streams:
            stream.cancel()
        await asyncio.gather(*streams, return_exceptions=True)


async def hold_stream(client: httpx.AsyncClient, run_id: int | None, tally: Tally, until: float) -> None:
    """Hold a live-curve stream open until ``until``, opening it again when it is refused or ends."""
    loop = asyncio.get_running_loop()
    path = f"/api/runs/{run_id}/events"
    while run_id is not None and loop.time() < until:
        try:
            async with client.stream("GET", path, timeout=httpx.Timeout(30, read=None)) as response:
                tally.hostile[f"stream {response.status_code}"] += 1
                async for _ in response.aiter_lines():
                    if loop.time() >= until:
                        return
        except httpx.HTTPError:
            tally.hostile["stream failed"] += 1
        await asyncio.sleep(0.2)


async def enter_editor(client: httpx.AsyncClient, token: str, door: asyncio.Semaphore) -> Participant:
    """Join by link, consent, skip the optional questions, read the tutorial: the editor's page."""
    async with door:
        page = await client.get(f"/join/{token}", follow_redirects=True)
    page = await submit_form(client, page, "/s/consent", {"agree": "yes"})
    page = await submit_form(client, page, "/s/demographics", {})
    page = await submit_form(client, page, "/s/tutorial", {})
    if page.url.path != "/s/editor":
        raise RuntimeError(f"a participant ended on {page.url.path}, not the editor ({page.status_code})")
    data = EDITOR_DATA.search(page.text)
    if data is None:
        raise RuntimeError("the editor page has no editor-data")
    return Participant(client, csrf_of(page), json.loads(data.group(1))["source"])


async def submit_form(
    client: httpx.AsyncClient, page: httpx.Response, path: str, fields: dict[str, str]
) -> httpx.Response:
    """Post a page's form with the CSRF token it carries; the page the server sends back."""
    if page.url.path != path:
        raise RuntimeError(f"a participant expected {path} but is on {page.url.path} ({page.status_code})")
    return await client.post(path, data={"csrf_token": csrf_of(page), **fields}, follow_redirects=True)


def csrf_of(page: httpx.Response) -> str:
    """The CSRF token in a page's meta tag."""
    match = CSRF.search(page.text)
    if match is None:
        raise RuntimeError(f"{page.url.path} has no CSRF token ({page.status_code})")
    return match.group(1)


async def work(editor: Participant, tally: Tally, until: float) -> None:
    """Autosave and start runs until ``until``, each on its own clock."""
    await asyncio.gather(autosaves(editor, tally, until), test_runs(editor, tally, until))


async def ticks(period: float, until: float) -> AsyncIterator[None]:
    """Every ``period`` seconds from a random phase until ``until`` (spreads participants out)."""
    loop = asyncio.get_running_loop()
    moment = loop.time() + random.uniform(0, period)
    while True:
        now = loop.time()
        # Ticks missed while an answer was slow are skipped, as a browser's timer would.
        moment += period * max(0, math.ceil((now - moment) / period))
        if moment >= until:
            return
        await asyncio.sleep(moment - now)
        yield
        moment += period


async def autosaves(editor: Participant, tally: Tally, until: float) -> None:
    """Save changed code every SAVE_EVERY seconds, timing each save."""
    async for _ in ticks(SAVE_EVERY, until):
        async with editor.sending:
            started = time.perf_counter()
            response = await post_json(editor, "/api/editor/save", editor.next_code(), tally, "save")
            tally.save_ms.append((time.perf_counter() - started) * 1000)
        tally.saves += response is not None


async def test_runs(editor: Participant, tally: Tally, until: float) -> None:
    """Start a run every RUN_EVERY seconds and follow its live curve in the background."""
    async for _ in ticks(RUN_EVERY, until):
        async with editor.sending:
            started = time.perf_counter()
            response = await post_json(editor, "/api/editor/run", editor.next_code(), tally, "run")
            tally.run_start_ms.append((time.perf_counter() - started) * 1000)
        if response is None:
            continue
        run_id = response.get("run_id")
        if run_id is None:
            tally.errors["run refused: " + str((response.get("error") or {}).get("kind"))] += 1
            continue
        tally.runs_started += 1
        task = asyncio.create_task(follow_run(editor, run_id, tally))
        editor.following.add(task)
        task.add_done_callback(editor.following.discard)


async def post_json(
    editor: Participant, path: str, body: dict[str, Any], tally: Tally, name: str
) -> dict[str, Any] | None:
    """POST with the CSRF header; the JSON answer, or None after counting the error."""
    try:
        response = await editor.client.post(path, json=body, headers={"X-CSRF-Token": editor.csrf})
    except httpx.HTTPError as error:
        tally.errors[f"{name}: {type(error).__name__}"] += 1
        return None
    if response.status_code != 200:
        tally.errors[f"{name}: HTTP {response.status_code}"] += 1
        return None
    answer: dict[str, Any] = response.json()
    return answer


async def follow_run(editor: Participant, run_id: int, tally: Tally) -> None:
    """Read a run's server-sent events until its end, counting the points."""
    # No read timeout: a queued run sends nothing but a keep-alive every 15 s.
    timeout = httpx.Timeout(30, read=None)
    try:
        async with editor.client.stream("GET", f"/api/runs/{run_id}/events", timeout=timeout) as response:
            if response.status_code != 200:
                tally.errors[f"events: HTTP {response.status_code}"] += 1
                return
            await read_events(response, tally)
    except httpx.HTTPError as error:
        tally.errors[f"events: {type(error).__name__}"] += 1


async def read_events(response: httpx.Response, tally: Tally) -> None:
    """Count `batch` events; record the `end` event's status."""
    name = ""
    async for line in response.aiter_lines():
        if line.startswith("event: "):
            name = line.removeprefix("event: ")
        elif line.startswith("data: ") and name == "batch":
            tally.points += 1
        elif line.startswith("data: ") and name == "end":
            tally.outcomes[json.loads(line.removeprefix("data: "))["status"]] += 1
            return


async def stop_following(editors: list[Participant]) -> None:
    """Close the live curves of runs still going when the window ends."""
    tasks = [task for editor in editors for task in editor.following]
    for task in tasks:
        task.cancel()
    await asyncio.gather(*tasks, return_exceptions=True)


def percentile(values: list[float], share: float) -> float | None:
    """The nearest-rank percentile (``share`` in 0..100), or None without values."""
    if not values:
        return None
    ordered = sorted(values)
    return ordered[max(0, math.ceil(share / 100 * len(ordered)) - 1)]


def summary(tally: Tally, participants: int, seconds: int, database: str) -> dict[str, Any]:
    """The figures as plain data."""
    p95 = percentile(tally.save_ms, 95)
    return {
        "participants": participants,
        "seconds": seconds,
        "cores": os.cpu_count(),
        "database": database,
        "autosaves": tally.saves,
        "autosave_ms": latencies(tally),
        "errors": dict(tally.errors),
        "runs_started": tally.runs_started,
        "runs_finished": sum(tally.outcomes.values()),
        "run_outcomes": dict(tally.outcomes),
        "run_start_p95_ms": percentile(tally.run_start_ms, 95),
        "points": tally.points,
        "target_p95_ms": TARGET_P95_MS,
        "target_met": p95 is not None and p95 < TARGET_P95_MS and not tally.errors,
    }


def milliseconds(value: float | None) -> str:
    """A latency for the table."""
    return "-" if value is None else f"{value:.1f} ms"


def figures_table(figures: dict[str, Any]) -> Table:
    """The figures as a table for the terminal."""
    saves = figures["autosave_ms"]
    table = Table(
        "figure",
        "value",
        title=f"{figures['participants']} participants, {figures['seconds']} s, "
        f"{figures['database']}, {figures['cores']} cores, load {figures['load_average']}",
    )
    rows = [
        ("autosaves", str(figures["autosaves"])),
        *((f"autosave {name}", milliseconds(saves[name])) for name in ("p50", "p95", "p99", "max")),
        ("errors", ", ".join(f"{k}: {v}" for k, v in figures["errors"].items()) or "0"),
        ("runs started", str(figures["runs_started"])),
        (
            "runs finished",
            f"{figures['runs_finished']} "
            f"({', '.join(f'{k} {v}' for k, v in figures['run_outcomes'].items())})",
        ),
        ("run start p95", milliseconds(figures["run_start_p95_ms"])),
        ("live points received", str(figures["points"])),
        ("autosave p95 < 100 ms, no errors", "yes" if figures["target_met"] else "NO"),
    ]
    if "honest_autosave_ms" in figures:
        for phase, values in figures["honest_autosave_ms"].items():
            shown = " / ".join(milliseconds(values[name]) for name in ("p50", "p95", "p99"))
            rows.append((f"honest autosave p50/p95/p99 {phase.replace('_', ' ')}", shown))
        rows.append(("p95 with / without the hostile client", str(figures["hostile_p95_ratio"])))
        rows.append(
            (
                "hostile client's answers",
                ", ".join(f"{k}: {v}" for k, v in figures["hostile_answers"].items()),
            )
        )
    for row in rows:
        table.add_row(*row)
    return table

"""What the sandbox costs: the participant tests run in this process, in a plain child
process, and in the bubblewrap jail, interleaved in one sitting so machine load hits all three.

``sasslab bench --sandbox`` prints and returns the figures. The in-process run is what
``sasslab train --no-sandbox`` does in a process whose engine is already loaded. A worker
runs each job in a jailed child it started when its previous run ended (a spare, already
warm): the sandbox's overhead is that run's wall time minus the in-process one. A cold
child (``sasslab train``) also pays for a fresh interpreter and the engine's load.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from app.rl.runs import RunRequest, stream
from worker.sandbox.jail import Jail, find_jail
from worker.sandbox.limits import limits_for
from worker.sandbox.supervisor import Child, run_sandboxed

Log = Callable[[str], None]
SPARE_WARM_SECONDS = 3.0
"""How long a spare child has to warm up (a worker starts it when the previous run ends)."""
REFERENCE = Path(__file__).resolve().parents[1] / "study_assets" / "reference"
CASES = {
    "soccer Q": RunRequest("soccer-v1", "Q"),
    "soccer QS (reference, compiled)": RunRequest(
        "soccer-v1", "QS", (REFERENCE / "soccer" / "qs_shift_mirror.py").read_text()),
    "pursuit Q": RunRequest("pursuit-v1", "Q"),
    "pursuit QR (toward the prey)": RunRequest(
        "pursuit-v1", "QR", (REFERENCE / "pursuit" / "qr_toward_prey.py").read_text()),
}


def in_process(request: RunRequest) -> float:
    """Wall seconds of the run in this process (engine loaded, participant file compiled anew)."""
    started = time.perf_counter()
    for record in stream(request):
        if record["type"] == "result" and record.get("error"):
            raise RuntimeError(record["error"])
    return time.perf_counter() - started


def in_child(jail: Jail, request: RunRequest) -> float:
    """Wall seconds of the run in a child process started by ``jail``."""
    started = time.perf_counter()
    outcome = run_sandboxed(jail, request.as_dict(), limits_for(request.domain, request.protocol))
    if outcome.status != "succeeded":
        raise RuntimeError(f"{outcome.error} {outcome.detail}")
    return time.perf_counter() - started


def with_spare(jail: Jail, request: RunRequest) -> float:
    """Wall seconds of the run in a jailed child started (and warmed) earlier, as workers do."""
    limits = limits_for(request.domain, request.protocol)
    spare = Child(jail, limits.tmp_mb, spare=True)
    time.sleep(SPARE_WARM_SECONDS)
    started = time.perf_counter()
    outcome = run_sandboxed(jail, request.as_dict(), limits, child=spare)
    if outcome.status != "succeeded":
        raise RuntimeError(f"{outcome.error} {outcome.detail}")
    return time.perf_counter() - started


def measure(request: RunRequest, jail: Jail, rounds: int) -> dict[str, float]:
    """Median wall seconds of each way of running, interleaved round by round."""
    ways: dict[str, Callable[[], float]] = {
        "in_process": lambda: in_process(request),
        "plain_child": lambda: in_child(Jail(None), request),
        "sandboxed": lambda: in_child(jail, request),
        "sandboxed_spare": lambda: with_spare(jail, request),
    }
    times: dict[str, list[float]] = {name: [] for name in ways}
    for _ in range(rounds):
        for name, way in ways.items():
            times[name].append(way())
    medians = {name: statistics.median(values) for name, values in times.items()}
    medians["overhead"] = medians["sandboxed_spare"] - medians["in_process"]
    medians["overhead_cold"] = medians["sandboxed"] - medians["in_process"]
    medians["jail_only"] = medians["sandboxed"] - medians["plain_child"]
    return medians


def run_sandbox_benchmarks(rounds: int = 5, log: Log = print) -> dict[str, Any]:
    """The sandbox's overhead on each participant test."""
    jail = find_jail(allow_unsandboxed=False)
    in_process(CASES["soccer Q"])  # load the engine before timing anything
    figures: dict[str, Any] = {"sandbox": jail.description, "rounds": rounds}
    for name, request in CASES.items():
        medians = measure(request, jail, rounds)
        figures[name] = medians
        log(f"{name}: in process {medians['in_process']:.2f} s; sandboxed, as a worker runs it "
            f"(spare child) {medians['sandboxed_spare']:.2f} s: overhead {medians['overhead']:+.2f} s; "
            f"a cold sandboxed child {medians['sandboxed']:.2f} s ({medians['overhead_cold']:+.2f} s), "
            f"a cold plain child {medians['plain_child']:.2f} s (the jail itself "
            f"{medians['jail_only']:+.2f} s)")
    return figures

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

from app.rl.limits import limits_for
from app.rl.runs import RunRequest, stream
from worker.sandbox.jail import Jail, find_jail
from worker.sandbox.supervisor import Child, run_sandboxed

Log = Callable[[str], None]
SPARE_WARM_SECONDS = 3.0
"""How long a spare child has to warm up (a worker starts it when the previous run ends)."""
REFERENCE = Path(__file__).resolve().parents[1] / "study_assets" / "reference"
CASES = {
    "soccer Q": RunRequest("soccer-v1", "Q"),
    "soccer QS (reference, compiled)": RunRequest(
        "soccer-v1", "QS", source=(REFERENCE / "soccer" / "qs_shift_mirror.py").read_text()
    ),
    "pursuit Q": RunRequest("pursuit-v1", "Q"),
    "pursuit QR (toward the prey)": RunRequest(
        "pursuit-v1", "QR", source=(REFERENCE / "pursuit" / "qr_toward_prey.py").read_text()
    ),
}


Timing = tuple[float, float]
"""(wall seconds of the whole run, seconds the engine itself reported)."""


def in_process(request: RunRequest) -> Timing:
    """The run in this process (engine loaded, participant file compiled anew)."""
    started = time.perf_counter()
    engine = 0.0
    for record in stream(request):
        if record["type"] == "result":
            if record.get("error"):
                raise RuntimeError(record["error"])
            engine = record["seconds"]
    return time.perf_counter() - started, engine


def in_child(jail: Jail, request: RunRequest, spare: bool = False) -> Timing:
    """The run in a child started by ``jail``; ``spare``: started and warmed earlier, as workers do."""
    limits = limits_for(request.domain, request.procedure)
    child = None
    if spare:
        child = Child(jail, limits.tmp_mb, spare=True)
        time.sleep(SPARE_WARM_SECONDS)
    started = time.perf_counter()
    outcome = run_sandboxed(jail, request.as_dict(), limits, child=child)
    if outcome.status != "succeeded" or outcome.result is None:
        raise RuntimeError(f"{outcome.error} {outcome.detail}")
    return time.perf_counter() - started, float(outcome.result["seconds"])


def measure(request: RunRequest, jail: Jail, rounds: int) -> dict[str, float]:
    """Median seconds of each way of running, interleaved round by round.

    The engine's own time varies by several per cent from run to run on a shared machine
    (more than the sandbox costs on a long run), so besides whole wall times this reports
    the sandbox's part of each run: its wall time minus the engine's own time, against the
    same difference in process (``fixed_overhead``), and the engine's speed in the jail.
    """
    ways: dict[str, Callable[[], Timing]] = {
        "in_process": lambda: in_process(request),
        "plain_child": lambda: in_child(Jail(None), request),
        "sandboxed": lambda: in_child(jail, request),
        "sandboxed_spare": lambda: in_child(jail, request, spare=True),
    }
    timings: dict[str, list[Timing]] = {name: [] for name in ways}
    for _ in range(rounds):
        for name, way in ways.items():
            timings[name].append(way())
    figures = {name: statistics.median(wall for wall, _ in values) for name, values in timings.items()}
    around = {
        name: statistics.median(wall - engine for wall, engine in values) for name, values in timings.items()
    }
    engine = {name: statistics.median(e for _, e in values) for name, values in timings.items()}
    figures["overhead"] = figures["sandboxed_spare"] - figures["in_process"]
    figures["overhead_cold"] = figures["sandboxed"] - figures["in_process"]
    figures["jail_only"] = figures["sandboxed"] - figures["plain_child"]
    figures["fixed_overhead"] = around["sandboxed_spare"] - around["in_process"]
    figures["fixed_overhead_cold"] = around["sandboxed"] - around["in_process"]
    figures["engine_speed_in_jail"] = engine["in_process"] / engine["sandboxed_spare"]
    return figures


def run_sandbox_benchmarks(rounds: int = 5, log: Log = print) -> dict[str, Any]:
    """The sandbox's overhead on each participant test."""
    jail = find_jail(allow_unsandboxed=False)
    in_process(CASES["soccer Q"])  # load the engine before timing anything
    figures: dict[str, Any] = {"sandbox": jail.description, "rounds": rounds}
    for name, request in CASES.items():
        medians = measure(request, jail, rounds)
        figures[name] = medians
        log(
            f"{name}: in process {medians['in_process']:.2f} s; sandboxed as a worker runs it "
            f"(spare child) {medians['sandboxed_spare']:.2f} s ({medians['overhead']:+.2f} s), of which "
            f"the sandbox's own part {medians['fixed_overhead']:+.2f} s, engine speed in the jail "
            f"{medians['engine_speed_in_jail']:.2f}x; cold sandboxed child {medians['sandboxed']:.2f} s "
            f"({medians['overhead_cold']:+.2f} s, own part {medians['fixed_overhead_cold']:+.2f} s); "
            f"cold plain child {medians['plain_child']:.2f} s "
            f"(the jail itself {medians['jail_only']:+.2f} s)"
        )
    return figures

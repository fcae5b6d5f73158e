"""An agent's average and asymptotic scores over many repetitions, with standard errors, the
repetitions shared among processes: the figures of the README's fidelity table.

    python -m benchmarks.fidelity pursuit Q --procedure evaluate --option study_timing=true \
        --repetitions 50 --jobs 2
    python -m benchmarks.fidelity pursuit QR --agent study_assets/reference/pursuit/qr_toward_prey.py ...

Repetition k is the one `sasslab train --seed S --repetitions N` plays as its k-th (each has
its own generator, spawned from the seed), so the figures equal a single run's. Reference
agents run in this process, unsandboxed: only trusted files belong here.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from app.rl.runs import RunRequest, stream


def repetitions_of(request: dict[str, Any]) -> list[list[float]]:
    """The curves of one slice of repetitions (run in a worker process)."""
    for record in stream(RunRequest.from_dict(request)):
        if record["type"] == "result":
            if record.get("error"):
                raise RuntimeError(f"the agent failed: {record['error']}")
            curves: list[list[float]] = record["curves"]
            return curves
    raise RuntimeError("the run ended without a result")


def slices(repetitions: int, jobs: int) -> list[tuple[int, int]]:
    """(first repetition, count) for each job, as even as they come."""
    size, extra = divmod(repetitions, jobs)
    out, first = [], 0
    for job in range(jobs):
        count = size + (job < extra)
        if count:
            out.append((first, count))
        first += count
    return out


def summary(curves: list[list[float]]) -> dict[str, float]:
    """Mean and standard error over repetitions of each repetition's average and last point."""
    averages = np.array([np.mean(curve) for curve in curves])
    lasts = np.array([curve[-1] for curve in curves])
    n = len(curves)

    def stderr(values: np.ndarray) -> float:
        return float(values.std(ddof=1) / math.sqrt(n)) if n > 1 else 0.0

    return {
        "repetitions": n,
        "average": float(averages.mean()),
        "average_stderr": stderr(averages),
        "asymptotic": float(lasts.mean()),
        "asymptotic_stderr": stderr(lasts),
    }


def parse_option(text: str) -> tuple[str, bool]:
    """NAME=true|false."""
    name, _, value = text.partition("=")
    if value not in ("true", "false"):
        raise argparse.ArgumentTypeError(f"{text!r}: give NAME=true or NAME=false")
    return name, value == "true"


def main() -> None:
    """Run the slices in parallel, then print (and optionally save) the summary."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("domain")
    parser.add_argument("condition")
    parser.add_argument("--agent", type=Path, help="The reference agent's Python file.")
    parser.add_argument("--procedure", default="evaluate")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repetitions", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--option", type=parse_option, action="append", default=[])
    parser.add_argument("--json", type=Path, help="Write the summary and the curves here.")
    args = parser.parse_args()
    base = {
        "domain": args.domain,
        "condition": args.condition,
        "source": args.agent.read_text() if args.agent else None,
        "procedure": args.procedure,
        "seed": args.seed,
        "options": dict(args.option),
    }
    requests = [
        {**base, "first_repetition": first, "repetitions": count}
        for first, count in slices(args.repetitions, args.jobs)
    ]
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=len(requests)) as pool:
        curves = [curve for part in pool.map(repetitions_of, requests) for curve in part]
    figures = {**summary(curves), "wall_seconds": round(time.perf_counter() - started, 1)}
    print(json.dumps({**{k: v for k, v in base.items() if k != "source"}, **figures}, indent=2))
    if args.json:
        args.json.write_text(json.dumps({**figures, "request": base, "curves": curves}))


if __name__ == "__main__":
    main()

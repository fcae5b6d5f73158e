"""The reference agents' participant tests, timed on this engine and, side by side, on another.

``python benchmarks/agents.py NAME ...`` times each named agent in this process and prints
one JSON line per agent; with ``PYTHONPATH`` set to another checkout of the project it times
that checkout's engine (the script uses only the engine's public calls), which is how
``SASSLAB_BENCH_BEFORE`` compares two engines in one run, alternating agent by agent.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "study_assets" / "reference"


@dataclass(frozen=True)
class Agent:
    """One reference agent: its domain, condition and file (None: the baseline Q agent)."""

    domain: str
    condition: str
    path: str | None
    tile_coding: bool = False


AGENTS = {
    "pursuit Q": Agent("pursuit", "Q", None),
    "pursuit QR toward the prey": Agent("pursuit", "QR", "pursuit/qr_toward_prey.py"),
    "pursuit QS symmetry": Agent("pursuit", "QS", "pursuit/qs_symmetry.py"),
    "pursuit QA relative": Agent("pursuit", "QA", "pursuit/qa_relative.py"),
    "pursuit QA tiles (Brys)": Agent("pursuit", "QA", "pursuit/qa_tiles_brys.py", tile_coding=True),
    "soccer Q": Agent("soccer", "Q", None),
    "soccer QR potential": Agent("soccer", "QR", "soccer/qr_pbrs.py"),
    "soccer QS shift and mirror": Agent("soccer", "QS", "soccer/qs_shift_mirror.py"),
    "soccer QA distance": Agent("soccer", "QA", "soccer/qa_distance.py"),
}
GOALS = {
    "pursuit Q": 5.0,
    "pursuit QR toward the prey": 3.0,
    "pursuit QS symmetry": 8.0,
    "pursuit QA tiles (Brys)": 10.0,
    "soccer QS shift and mirror": 0.5,
}
"""Seconds a participant may wait for the test of these agents (issue 11)."""


def time_agent(name: str) -> dict[str, Any]:
    """One participant test of a reference agent in this process, its compilation included."""
    from app.rl.agents.config import PURSUIT_TILES_LEARNER, AgentSpec
    from app.rl.domains.registry import get_domain
    from app.rl.hooks import load_hooks
    from app.rl.training import get_procedure, run_procedure

    agent = AGENTS[name]
    domain = get_domain(agent.domain)
    hooks = None
    if agent.path:
        path = REFERENCE / agent.path
        hooks = load_hooks(
            path.read_text(), agent.condition, domain.rules, tile_coding=agent.tile_coding, filename=str(path)
        )
    learner = PURSUIT_TILES_LEARNER if agent.tile_coding else domain.learner
    spec = AgentSpec(agent.condition, learner, domain.default_options(), tile_coding=agent.tile_coding)
    started, cpu_started = time.perf_counter(), time.process_time()
    result = run_procedure(domain, spec, hooks, get_procedure(domain, "test"), 0, repetitions=1)
    return {
        "seconds": time.perf_counter() - started,
        "cpu_seconds": time.process_time() - cpu_started,
        "env_steps": result.env_steps,
        "hook_calls": result.hook_calls,
        "average": result.average,
        "asymptotic": result.asymptotic,
    }


def time_in_child(name: str, tree: Path | None) -> dict[str, Any]:
    """``time_agent`` in a fresh process, on the engine of ``tree`` (None: this checkout)."""
    env = dict(os.environ, PYTHONPATH=str(tree or ROOT))
    if tree is not None:  # its own compile cache: numba's index would flip between the two sources
        env["SASSLAB_NUMBA_CACHE"] = env.get("SASSLAB_BENCH_BEFORE_CACHE", str(tree / ".numba-cache"))
    command = [sys.executable, __file__, name]
    out = subprocess.run(command, check=True, capture_output=True, text=True, env=env, cwd=tree or ROOT)
    figures: dict[str, Any] = json.loads(out.stdout.splitlines()[-1])["figures"]
    return figures


Log = Callable[..., None]


def python_rates(budget: float) -> dict[str, float]:
    """Steps per second of the pure-Python reference's Q agents (benchmarks/reference.py)."""
    from benchmarks import reference

    soccer = reference.soccer_test(seed=0, max_seconds=budget)
    pursuit = reference.pursuit_test(seed=0, max_seconds=budget)
    return {
        "soccer": soccer["env_steps"] / soccer["seconds"],
        "pursuit": pursuit["env_steps"] / pursuit["seconds"],
    }


def compare_agents(before: Path | None, rounds: int, log: Log, budget: float = 10.0) -> dict[str, Any]:
    """Every reference agent on this engine (and on ``before``'s), alternating; medians.

    Beside them, the pure-Python reference's time for the same steps at its Q agent's rate
    (a participant's function would only add to it).
    """
    rates = python_rates(budget)
    figures: dict[str, Any] = {"python_steps_per_s": rates}
    for name in AGENTS:
        runs: dict[str, list[dict[str, Any]]] = {"after": [], "before": []}
        for _ in range(rounds):
            runs["after"].append(time_in_child(name, None))
            if before is not None:
                runs["before"].append(time_in_child(name, before))
        row: dict[str, Any] = {side: median_run(side_runs) for side, side_runs in runs.items() if side_runs}
        row["goal_seconds"] = GOALS.get(name)
        row["python_seconds"] = row["after"]["env_steps"] / rates[AGENTS[name].domain]
        figures[name] = row
        previous = f"{side_figures(row['before'])} before, " if "before" in row else ""
        log(
            f"{name}: {previous}{side_figures(row['after'])} now; pure Python about "
            f"{row['python_seconds']:.0f} s (goal {GOALS.get(name, '-')} s)"
        )
    return figures


def side_figures(run: dict[str, Any]) -> str:
    """A run's wall and CPU seconds, as the log shows them."""
    return f"{run['seconds']:.2f} s ({run['cpu_seconds']:.2f} s CPU)"


def median_run(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The run of median CPU seconds (the machine is shared: wall time follows its load), with
    every run's seconds beside it."""
    ordered = sorted(runs, key=lambda run: run["cpu_seconds"])
    middle = dict(ordered[(len(ordered) - 1) // 2])
    middle["all_seconds"] = [run["seconds"] for run in runs]
    middle["all_cpu_seconds"] = [run["cpu_seconds"] for run in runs]
    return middle


if __name__ == "__main__":
    for agent_name in sys.argv[1:]:
        print(json.dumps({"agent": agent_name, "figures": time_agent(agent_name)}), flush=True)

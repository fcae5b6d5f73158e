"""A Mario agent's participant test, timed: 7,500 learning games on one core.

    python -m benchmarks.mario_learning [--games 7500] [--seed 0] [--json FILE]
        [--condition QS --agent study_assets/reference/mario/qs_run_and_fire.py]

The loop is compiled (or loaded from the cache) by a two-game run before the clock starts,
so the figure is the engine's time on a warm worker. Reports the seconds, the ticks played
and their rate, the mean episode length, the states visited, the bytes of the tables
(weights, trace positions, state index) at the end and the process's peak memory, and the
first and last ten 100-game batch means (MARIO.md: the participant test's curve), and the
calls of the participant's functions (which stay in Python for Mario).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.rl.agents.config import AgentSpec
from app.rl.domains.mario.learn import MarioAgent
from app.rl.domains.registry import get_domain
from app.rl.hooks import load_hooks
from app.rl.training import new_trainer


def new_agent(seed: int, condition: str, source: str | None) -> MarioAgent:
    """The agent the participant test trains for ``condition`` (its file's functions)."""
    domain = get_domain("mario-v1")
    hooks = load_hooks(source, condition, domain.rules) if source else None
    spec = AgentSpec(condition, domain.learner, domain.default_options())
    agent = new_trainer(domain, spec, hooks, np.random.default_rng(seed))
    assert isinstance(agent, MarioAgent)
    return agent


def measure(games: int, seed: int, condition: str = "Q", source: str | None = None) -> dict[str, Any]:
    """One timed run of ``games`` learning games."""
    new_agent(seed, condition, source).play(2)  # compiles, or loads the cache
    agent = new_agent(seed, condition, source)
    started = time.perf_counter()
    scores = agent.play(games)
    seconds = time.perf_counter() - started
    hooks = agent.bridge.hooks if agent.bridge else None
    batches = scores[: games // 100 * 100].reshape(-1, 100).mean(axis=1)
    return {
        "condition": condition,
        "games": games,
        "seconds": round(seconds, 3),
        "ticks": agent.ticks,
        "ticks_per_second": round(agent.ticks / seconds),
        "mean_episode_ticks": round(agent.ticks / games, 1),
        "states_visited": agent.states_visited,
        "table_mib": round(agent.table_bytes() / 2**20, 1),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "first_batches_mean": round(float(batches[:10].mean()), 1),
        "last_batches_mean": round(float(batches[-10:].mean()), 1),
        "hook_calls": hooks.calls if hooks else 0,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--games", type=int, default=7_500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--condition", default="Q", choices=["Q", "QR", "QS", "QRS"])
    parser.add_argument("--agent", type=Path, help="the participant's file (for QR, QS, QRS)")
    args = parser.parse_args()
    if (args.condition == "Q") != (args.agent is None):
        parser.error("--agent goes with --condition QR, QS or QRS, and they with it")
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    result = measure(args.games, args.seed, args.condition, args.agent.read_text() if args.agent else None)
    for name, value in result.items():
        print(f"{name:>20}: {value}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()

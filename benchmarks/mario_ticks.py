"""Ticks per second of the plain-Python Mario game and of its compiled twin, under random play.

    python -m benchmarks.mario_ticks [--games 30] [--rush 0.5] [--seed 0] [--json FILE]

Both play the same whole games (level and mode drawn as ``MarioEnv.reset`` draws them, then
RIGHT+JUMP+RUN with probability ``rush``, else a uniform action) and observe the state after
every tick as a learner would; both ratios' sides are measured in the same run, on one core.
The compiled side is compiled (or loaded from the cache) before its clock starts, and its
results must equal the plain side's, so the figures compare the same work.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from app.rl.domains.mario import kernel_play as kp
from app.rl.domains.mario.env import MarioEnv
from app.rl.domains.mario.game import N_ACTIONS, WON
from app.rl.domains.mario.kernel_state import new_game
from app.rl.domains.mario.observe import encode

RIGHT_JUMP_RUN = kp.RIGHT_JUMP_RUN


def plain_games(n_games: int, seed: int, rush: float) -> np.ndarray:
    """Rows (ticks, score, status) of the games played by the plain env."""
    rng, env = np.random.default_rng(seed), MarioEnv()
    results = np.zeros((n_games, 3), dtype=np.int64)
    for k in range(n_games):
        state, _ = env.reset(rng=rng)
        encode(state)
        terminated = False
        while not terminated:
            action = RIGHT_JUMP_RUN if rng.random() < rush else int(rng.random() * N_ACTIONS)
            state, _, terminated, _, info = env.step(action)
            encode(state)  # a learner's key, as the compiled side computes it
        results[k] = info["ticks"], info["score"], env.game.status
    return results


def compiled_games(n_games: int, seed: int, rush: float) -> np.ndarray:
    """Rows (ticks, score, status) of the same games played by the compiled twin."""
    results = np.zeros((n_games, 3), dtype=np.int64)
    kp.play_random(n_games, new_game(), np.random.default_rng(seed), rush, results)
    return results


Play = Callable[[int, int, float], np.ndarray]


def timed(play: Play, n_games: int, seed: int, rush: float) -> tuple[np.ndarray, float]:
    """The results of ``play`` and its wall time in seconds."""
    started = time.perf_counter()
    results = play(n_games, seed, rush)
    return results, time.perf_counter() - started


def run_mario_benchmark(n_games: int, seed: int, rush: float) -> dict[str, Any]:
    """Both sides' ticks per second and their ratio; RuntimeError if their games differ."""
    warm_started = time.perf_counter()
    compiled_games(1, seed, rush)  # compiles, or loads the disk cache
    warm_up = time.perf_counter() - warm_started
    plain, plain_seconds = timed(plain_games, n_games, seed, rush)
    compiled, _ = timed(compiled_games, n_games, seed, rush)
    # The compiled side is too quick to time on the plain side's games: it plays more of them.
    repeats = 200
    many, compiled_seconds = timed(compiled_games, n_games * repeats, seed, rush)
    if not np.array_equal(plain, compiled):
        raise RuntimeError("the compiled twin's games differ from the plain game's")
    plain_ticks, compiled_ticks = int(plain[:, 0].sum()), int(many[:, 0].sum())
    plain_rate, compiled_rate = plain_ticks / plain_seconds, compiled_ticks / compiled_seconds
    return {
        "games": n_games,
        "rush": rush,
        "seed": seed,
        "wins": int((plain[:, 2] == WON).sum()),
        "plain_ticks": plain_ticks,
        "plain_ticks_per_second": round(plain_rate),
        "compiled_games": n_games * repeats,
        "compiled_ticks": compiled_ticks,
        "compiled_ticks_per_second": round(compiled_rate),
        "ratio": round(compiled_rate / plain_rate, 1),
        "compile_or_load_seconds": round(warm_up, 2),
    }


def main() -> None:
    """Measure, print the figures as JSON and optionally save them."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--games", type=int, default=30)
    parser.add_argument("--rush", type=float, default=0.5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="Write the figures here.")
    args = parser.parse_args()
    figures = run_mario_benchmark(args.games, args.seed, args.rush)
    print(json.dumps(figures, indent=2))
    if args.json:
        args.json.write_text(json.dumps(figures))


if __name__ == "__main__":
    main()

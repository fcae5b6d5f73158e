"""Compiled drivers of the Mario twin: given actions (for equivalence tests) and random play.

``play_actions(level_seed, mode, actions)`` plays one episode and returns what happened at
every tick; ``play_random(n_games, g, rng, rush, results)`` plays whole games with a random
policy, drawing from ``rng`` as ``MarioEnv.reset`` does for each level and mode, for speed
measurements.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from app.rl.agents.jit import hot, top
from app.rl.domains.mario.env import N_LEVEL_SEEDS, N_MODES
from app.rl.domains.mario.game import N_ACTIONS, RUNNING
from app.rl.domains.mario.kernel import reset, tick
from app.rl.domains.mario.kernel_observe import observe
from app.rl.domains.mario.kernel_state import BONUS, STATUS, TICKS, Game, X, Y, new_game

RIGHT_JUMP_RUN = 11
RESULT_TICKS, RESULT_BONUS, RESULT_STATUS = 0, 1, 2
"""Columns of ``play_random``'s results: ticks played, final bonus (the score), status."""


class Played(NamedTuple):
    """One episode, tick by tick: each array has one entry per tick played."""

    start: int  # the state's key before the first tick
    rewards: np.ndarray  # int64
    keys: np.ndarray  # int64: the state's key after the tick
    status: np.ndarray  # int64: RUNNING, WON or DEAD after the tick
    bonus: np.ndarray  # int64: the bonus total after the tick
    x: np.ndarray  # float64: Mario's position after the tick
    y: np.ndarray  # float64


@top
def play_into(
    g: Game, level_seed: int, mode: int, actions: np.ndarray, out: np.ndarray, where: np.ndarray
) -> int:
    """Play ``actions`` until the episode ends; rewards, keys, status, bonus per tick in the
    columns of ``out`` and Mario's (x, y) in ``where``; the start key is ``out[0, 0]`` and the
    ticks are rows 1 .. n. Returns n, the ticks played."""
    reset(g, level_seed, mode)
    out[0, 0] = observe(g, g.state)
    n = 0
    while n < actions.shape[0] and g.game[STATUS] == RUNNING:
        reward = tick(g, actions[n])
        n += 1
        out[n, 0] = reward
        out[n, 1] = observe(g, g.state)
        out[n, 2] = g.game[STATUS]
        out[n, 3] = g.game[BONUS]
        where[n, 0], where[n, 1] = g.mario[X], g.mario[Y]
    return n


def play_actions(level_seed: int, mode: int, actions: np.ndarray) -> Played:
    """One episode of the compiled game with ``actions`` (one a tick, until the game ends)."""
    actions = np.ascontiguousarray(actions, dtype=np.int64)
    out = np.zeros((len(actions) + 1, 4), dtype=np.int64)
    where = np.zeros((len(actions) + 1, 2), dtype=np.float64)
    n = play_into(new_game(), level_seed, mode, actions, out, where)
    ticks = slice(1, n + 1)
    return Played(
        start=int(out[0, 0]),
        rewards=out[ticks, 0],
        keys=out[ticks, 1],
        status=out[ticks, 2],
        bonus=out[ticks, 3],
        x=where[ticks, 0],
        y=where[ticks, 1],
    )


@hot
def random_action(rng: np.random.Generator, rush: float) -> int:
    """RIGHT+JUMP+RUN with probability ``rush``, else uniform over the 12 actions."""
    if rng.random() < rush:
        return RIGHT_JUMP_RUN
    return int(rng.random() * N_ACTIONS)


@top
def play_random(n_games: int, g: Game, rng: np.random.Generator, rush: float, results: np.ndarray) -> int:
    """Play ``n_games`` whole games with ``random_action``, observing every tick as a learner
    would; each game's ticks, score and status go to a row of ``results``. The ticks in all."""
    total = 0
    for game in range(n_games):
        level_seed = int(rng.random() * N_LEVEL_SEEDS)
        mode = int(rng.random() * N_MODES)
        reset(g, level_seed, mode)
        observe(g, g.state)
        while g.game[STATUS] == RUNNING:
            tick(g, random_action(rng, rush))
            observe(g, g.state)
        results[game, RESULT_TICKS] = g.game[TICKS]
        results[game, RESULT_BONUS] = g.game[BONUS]
        results[game, RESULT_STATUS] = g.game[STATUS]
        total += g.game[TICKS]
    return total

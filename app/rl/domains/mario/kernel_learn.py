"""Compiled Mario learning: Watkins Q(lambda) over the visited states, one decision a tick.

A state's packed key (kernel_observe) goes through the state index to a dense row, so the
shared kernels (values, choose, td_update, after_choice) work on rows as on any RAW table;
the weights have a row per visited state, not per possible one (3.65e10).

The participant's functions are called with rows (C callbacks into Python, where rows
become states again through the index's ``row_keys``); a similarity answer's states get
rows as they are met, so a tick reserves room for a whole answer's.

``play`` returns GROW before a tick that could need a row the tables lack; the caller grows
the index, the weights (``grown_learner``) and the hook cache and calls again, and the game goes on where
it stopped: the game in progress lives in ``g`` and its pending row and action in ``ep``.
Each game draws its level seed and mode from ``rng`` as ``MarioEnv.reset`` does, then the
choices draw from it as in the other domains.
"""

from __future__ import annotations

import math

import numpy as np

from app.rl.agents.jit import hot, top
from app.rl.agents.kernels import (
    C_SIMILAR,
    C_TIES,
    FAILED,
    GROW,
    OK,
    P_EPSILON,
    S_STEPS,
    after_choice,
    cache_full,
    choose,
    clear_traces,
    shaped_reward,
    td_update,
    values,
)
from app.rl.agents.slots import Slots
from app.rl.agents.state_index import USED_ROWS, index_full, row_for_key
from app.rl.agents.tables import MAX_PAIRS
from app.rl.domains.mario.env import N_LEVEL_SEEDS, N_MODES
from app.rl.domains.mario.game import N_ACTIONS, RUNNING
from app.rl.domains.mario.kernel import reset, tick
from app.rl.domains.mario.kernel_observe import observe
from app.rl.domains.mario.kernel_state import BONUS, STATUS
from app.rl.domains.mario.kernel_update import update_with_next_action

OPTION_SLOTS = Slots(np.int64, ("similar_next_action",))
"""The study options the loop reads (MarioOptions)."""
O_SIMILAR_NEXT_ACTION = OPTION_SLOTS.index("similar_next_action")

EPISODE_SLOTS = Slots(np.int64, ("in_game", "row", "action"))
"""The game in progress between calls: whether there is one, its state's row, the action."""
IN_GAME = EPISODE_SLOTS.index("in_game")
ROW = EPISODE_SLOTS.index("row")
ACTION = EPISODE_SLOTS.index("action")

NEW_ROWS_PER_TICK = 2
"""A tick meets at most two new states: a new game's first and the tick's next state."""

ROW_BOUND = 1 << 24
"""At most this many rows (visited or similar states): the shaping cache's keys are
(row * actions + action) * ROW_BOUND + next row, as a dense domain's use its state count."""


@hot
def rows_a_tick_may_add(cfg):  # type: ignore[no-untyped-def]
    """New rows one tick may need: its states', and a similarity answer's (each pair's state)."""
    return NEW_ROWS_PER_TICK + (MAX_PAIRS if cfg[C_SIMILAR] else 0)


@hot
def room_for_a_tick(learner, index, cache, cfg):  # type: ignore[no-untyped-def]
    """Whether the index, the weights and the hook cache have room for one more tick."""
    reserve = rows_a_tick_may_add(cfg)
    if index_full(index, reserve) or cache_full(cache, 1):
        return False
    return index.counters[USED_ROWS] + reserve <= learner.q.shape[0]


@hot
def observed_row(g, index):  # type: ignore[no-untyped-def]
    """The row of the state Mario is in now."""
    return row_for_key(index, observe(g, g.state))


@hot
def decide(learner, cache, cfg, s, eps, rng, vals, rows, cbs):  # type: ignore[no-untyped-def]
    """An epsilon-greedy action in row ``s`` and whether it is greedy; -1 if a hook failed."""
    if values(learner, cache, cfg, s, vals, rows, cbs) != OK:
        return -1, False
    return choose(vals, N_ACTIONS, eps, cfg[C_TIES], rng)


@hot
def start_game(ep, g, learner, index, cache, cfg, eps, rng, vals, rows, cbs):  # type: ignore[no-untyped-def]
    """A new level and mode drawn as MarioEnv.reset draws them, and the first action."""
    level_seed = int(rng.random() * N_LEVEL_SEEDS)
    mode = int(rng.random() * N_MODES)
    reset(g, level_seed, mode)
    ep[ROW] = observed_row(g, index)
    ep[ACTION], _ = decide(learner, cache, cfg, ep[ROW], eps, rng, vals, rows, cbs)
    ep[IN_GAME] = 1
    return ep[ACTION] >= 0


@top
def play(  # type: ignore[no-untyped-def]
    n_games, learning, ep, g, learner, index, cache, cfg, par, opts, cbs, rng, results, stats, vals, rows
):
    """Play until ``n_games`` end (learning or greedy); (status, games ended).

    Each ended game's score (its final bonus total) goes to ``results``.
    """
    eps = par[P_EPSILON] if learning else 0.0
    # The study code's QS(lambda) chooses the next action before the update (kernel_update).
    choose_first = learning and opts[O_SIMILAR_NEXT_ACTION] != 0 and cfg[C_SIMILAR] != 0
    done = 0
    while done < n_games:
        if not room_for_a_tick(learner, index, cache, cfg):
            return GROW, done
        if ep[IN_GAME] == 0 and not start_game(ep, g, learner, index, cache, cfg, eps, rng, vals, rows, cbs):
            return FAILED, done
        s, a = ep[ROW], ep[ACTION]
        reward = float(tick(g, a))
        stats[S_STEPS] += 1
        s2 = observed_row(g, index)
        terminal = g.game[STATUS] != RUNNING
        action, greedy = a, True
        if choose_first and not terminal:
            action, greedy = decide(learner, cache, cfg, s2, eps, rng, vals, rows, cbs)
            if action < 0:
                return FAILED, done
        if learning:
            reward = shaped_reward(cache, cfg, s, a, s2, reward, cbs)
            if math.isnan(reward):
                return FAILED, done
            if choose_first:
                status = update_with_next_action(
                    learner, cache, cfg, par, s, a, reward, s2, terminal, action, vals, rows, cbs
                )
            else:
                status = td_update(learner, cache, cfg, par, s, a, reward, s2, terminal, vals, rows, cbs)
            if status != OK:
                return FAILED, done
        if terminal:
            results[done] = g.game[BONUS]
            done += 1
            ep[IN_GAME] = 0
            clear_traces(learner)
            continue
        if not choose_first:
            action, greedy = decide(learner, cache, cfg, s2, eps, rng, vals, rows, cbs)
            if action < 0:
                return FAILED, done
        if learning:
            after_choice(learner, par, greedy)
        ep[ROW], ep[ACTION] = s2, action
    return OK, done

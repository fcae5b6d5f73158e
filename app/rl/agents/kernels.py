"""Compiled learner steps shared by every domain: values, action choice, TD updates, traces.

A state maps to the weights it activates: its own row (RAW), the row of its abstract
state (ABSTRACT), or the rows of its tiles (TILES); Q(s, a) is the sum of the active rows'
weights for a. The participant's functions are reached through ctypes callbacks only on a
cache miss; a callback that failed answers -1 (or NaN) and the step returns FAILED, leaving
the error with the Python side.

The loops' small arrays are named by their ``Slots``: ``cfg`` (CONFIG_SLOTS), ``par``
(PARAMETER_SLOTS), ``stats`` (STAT_SLOTS) and ``cbs``, the callbacks' addresses
(CALLBACK_SLOTS).
"""

from __future__ import annotations

import math

import numpy as np

from app.rl.agents.callbacks import call_f3, call_i1, call_i2, prefetch_row
from app.rl.agents.jit import hot
from app.rl.agents.slots import Slots
from app.rl.agents.tables import (
    ABSTRACT,
    EMPTY,
    FAULT_ACTION,
    FAULT_CALLBACK,
    FAULT_FAILED,
    FAULT_NEXT_STATE,
    FAULT_STATE,
    LIVE_TRACES,
    RAW,
    USED_POOL,
    USED_SHAPE,
    USED_SIM,
    USED_TILES,
    WEIGHT_UPDATES,
    probe,
    short_of_room,
)

CONFIG_SLOTS = Slots(
    np.int64,
    (
        "mode",
        "uses_shaping",
        "uses_similar",
        "ties_random",
        "actions",
        "states",
        "direct_shaping",
        "direct_similar",
    ),
)
"""How the agent works: its feature mode (RAW, ABSTRACT, TILES), which hooks it uses, its
argmax tie rule, the domain's sizes, and whether shaping and similar are called directly
instead of cached (compiled hooks answer in nanoseconds, faster than a cache lookup that
misses the CPU caches)."""
C_MODE = CONFIG_SLOTS.index("mode")
C_SHAPING = CONFIG_SLOTS.index("uses_shaping")
C_SIMILAR = CONFIG_SLOTS.index("uses_similar")
C_TIES = CONFIG_SLOTS.index("ties_random")
C_ACTIONS = CONFIG_SLOTS.index("actions")
C_STATES = CONFIG_SLOTS.index("states")
C_DIRECT_SHAPING = CONFIG_SLOTS.index("direct_shaping")
C_DIRECT_SIMILAR = CONFIG_SLOTS.index("direct_similar")

PARAMETER_SLOTS = Slots(np.float64, ("alpha", "gamma", "epsilon", "lam", "trace_cutoff"))
"""The learner's parameters, named as in LearnerConfig."""
P_ALPHA = PARAMETER_SLOTS.index("alpha")
P_GAMMA = PARAMETER_SLOTS.index("gamma")
P_EPSILON = PARAMETER_SLOTS.index("epsilon")
P_LAMBDA = PARAMETER_SLOTS.index("lam")
P_CUTOFF = PARAMETER_SLOTS.index("trace_cutoff")

STAT_SLOTS = Slots(np.int64, ("env_steps",))
"""What the loops count for the run's report."""
S_STEPS = STAT_SLOTS.index("env_steps")

CALLBACK_SLOTS = Slots(np.int64, ("abstract", "tiles", "shaping", "similar"))
"""The addresses of the callbacks into the participant's functions, named as the functions."""
CB_ABSTRACT = CALLBACK_SLOTS.index("abstract")
CB_TILES = CALLBACK_SLOTS.index("tiles")
CB_SHAPING = CALLBACK_SLOTS.index("shaping")
CB_SIMILAR = CALLBACK_SLOTS.index("similar")

OK, FAILED, GROW = 0, 1, 2


@hot
def active_rows(cache, cfg, s, rows, cbs):  # type: ignore[no-untyped-def]
    """Write the weight rows state ``s`` activates into ``rows``; their count, or -1."""
    mode = cfg[C_MODE]
    if mode == RAW:
        rows[0] = s
        return 1
    if mode == ABSTRACT:
        row = cache.row_of[s]
        if row == EMPTY:
            row = call_i1(cbs[CB_ABSTRACT], s)
            if row < 0:
                return -1
            cache.row_of[s] = row
        rows[0] = row
        return 1
    off = cache.tile_off[s]
    if off == EMPTY:
        n = call_i1(cbs[CB_TILES], s)
        if n < 0 or cache.fault[FAULT_FAILED]:
            record_fault(cache, CB_TILES, s, 0, 0)
            return -1
        off = cache.used[USED_TILES]
        cache.tile_pool[off] = n
        for i in range(n):
            cache.tile_pool[off + 1 + i] = cache.scratch_key[i]
        cache.used[USED_TILES] = off + 1 + n
        cache.tile_off[s] = off
    n = cache.tile_pool[off]
    for i in range(n):
        rows[i] = cache.tile_pool[off + 1 + i]
    return n


@hot
def values(learner, cache, cfg, s, vals, rows, cbs):  # type: ignore[no-untyped-def]
    """Fill ``vals`` with Q(s, .); OK or FAILED."""
    q = learner.q
    if cfg[C_MODE] == RAW:  # the common case, without the indirection through rows
        for a in range(cfg[C_ACTIONS]):
            vals[a] = q[s, a]
        return OK
    n = active_rows(cache, cfg, s, rows, cbs)
    if n < 0:
        return FAILED
    n_actions = cfg[C_ACTIONS]
    for a in range(n_actions):
        vals[a] = 0.0
    # Row by row (each row's actions are adjacent); each vals[a] still sums rows in order.
    for i in range(n):
        row = rows[i]
        for a in range(n_actions):
            vals[a] += q[row, a]
    return OK


@hot
def weight(learner, cache, cfg, s, a, rows, cbs):  # type: ignore[no-untyped-def]
    """Q(s, a), or NaN if a hook failed.

    Reading the table directly (not through ``values``) keeps the loads independent,
    which measured twice as fast on the large Pursuit tables.
    """
    if cfg[C_MODE] == RAW:
        return learner.q[s, a]
    n = active_rows(cache, cfg, s, rows, cbs)
    if n < 0:
        return math.nan
    total = 0.0
    for i in range(n):
        total += learner.q[rows[i], a]
    return total


@hot
def best_value(learner, cache, cfg, s, vals, rows, cbs):  # type: ignore[no-untyped-def]
    """max_a Q(s, a), or NaN if a hook failed; ``vals`` is scratch."""
    q = learner.q
    n_actions = cfg[C_ACTIONS]
    if cfg[C_MODE] == RAW:
        best = q[s, 0]
        for a in range(1, n_actions):
            best = max(best, q[s, a])
        return best
    if values(learner, cache, cfg, s, vals, rows, cbs) != OK:
        return math.nan
    best = -math.inf
    for a in range(n_actions):
        best = max(best, vals[a])
    return best


@hot
def choose(vals, n_actions, epsilon, ties_random, rng):  # type: ignore[no-untyped-def]
    """Epsilon-greedy action over ``vals``, and whether it is greedy (for Watkins's cut)."""
    best = vals[0]
    for a in range(1, n_actions):
        if vals[a] > best:
            best = vals[a]
    if epsilon > 0.0 and rng.random() < epsilon:
        action = int(rng.random() * n_actions)
        return action, vals[action] == best
    if not ties_random:
        for a in range(n_actions):
            if vals[a] == best:
                return a, True
    ties = 0
    for a in range(n_actions):
        if vals[a] == best:
            ties += 1
    pick = int(rng.random() * ties) if ties > 1 else 0
    for a in range(n_actions):
        if vals[a] == best:
            if pick == 0:
                return a, True
            pick -= 1
    return 0, True


@hot
def record_fault(cache, which, s, a, s2):  # type: ignore[no-untyped-def]
    """Note which callback failed and its arguments, for the Python side to explain."""
    cache.fault[FAULT_FAILED] = 1
    cache.fault[FAULT_CALLBACK] = which
    cache.fault[FAULT_STATE] = s
    cache.fault[FAULT_ACTION] = a
    cache.fault[FAULT_NEXT_STATE] = s2


@hot
def shaping_value(cache, cfg, s, a, s2, cbs):  # type: ignore[no-untyped-def]
    """The participant's F(s, a, s2), cached; NaN if their function failed."""
    if cfg[C_DIRECT_SHAPING]:
        value = call_f3(cbs[CB_SHAPING], s, a, s2)
        if math.isnan(value) or cache.fault[FAULT_FAILED]:
            record_fault(cache, CB_SHAPING, s, a, s2)
            return math.nan
        return value
    n_states = cfg[C_STATES]
    key = (s * cfg[C_ACTIONS] + a) * n_states + s2
    i = probe(cache.shape_keys, key)
    if cache.shape_keys[i] == key:
        return cache.shape_vals[i]
    value = call_f3(cbs[CB_SHAPING], s, a, s2)
    if math.isnan(value) or cache.fault[FAULT_FAILED]:
        record_fault(cache, CB_SHAPING, s, a, s2)
        return math.nan
    cache.shape_keys[i] = key
    cache.shape_vals[i] = value
    cache.used[USED_SHAPE] += 1
    return value


@hot
def similar_pairs(cache, cfg, s, a, cbs):  # type: ignore[no-untyped-def]
    """(keys, sigmas, offset, count) of the similar pairs of (s, a); count -1 on failure.

    Called directly, the pairs are in the scratch buffers until the next callback.
    """
    if cfg[C_DIRECT_SIMILAR]:
        n = call_i2(cbs[CB_SIMILAR], s, a)
        if n < 0 or cache.fault[FAULT_FAILED]:
            record_fault(cache, CB_SIMILAR, s, a, 0)
            return cache.scratch_key, cache.scratch_sigma, 0, -1
        return cache.scratch_key, cache.scratch_sigma, 0, n
    key = s * cfg[C_ACTIONS] + a
    i = probe(cache.sim_keys, key)
    if cache.sim_keys[i] == key:
        return cache.pair_key, cache.pair_sigma, cache.sim_off[i], cache.sim_count[i]
    n = call_i2(cbs[CB_SIMILAR], s, a)
    if n < 0 or cache.fault[FAULT_FAILED]:
        record_fault(cache, CB_SIMILAR, s, a, 0)
        return cache.pair_key, cache.pair_sigma, 0, -1
    off = cache.used[USED_POOL]
    for j in range(n):
        cache.pair_key[off + j] = cache.scratch_key[j]
        cache.pair_sigma[off + j] = cache.scratch_sigma[j]
    cache.used[USED_POOL] = off + n
    cache.sim_keys[i] = key
    cache.sim_off[i] = off
    cache.sim_count[i] = n
    cache.used[USED_SIM] += 1
    return cache.pair_key, cache.pair_sigma, off, n


@hot
def add_to(learner, cache, cfg, s, a, amount, rows, cbs):  # type: ignore[no-untyped-def]
    """Add ``amount`` to the weights (s, a) activates; OK or FAILED."""
    if cfg[C_MODE] == RAW:
        learner.q[s, a] += amount
        learner.counters[WEIGHT_UPDATES] += 1
        return OK
    n = active_rows(cache, cfg, s, rows, cbs)
    if n < 0:
        return FAILED
    for i in range(n):
        learner.q[rows[i], a] += amount
    learner.counters[WEIGHT_UPDATES] += n
    return OK


@hot
def set_trace(learner, cfg, row, a, e):  # type: ignore[no-untyped-def]
    """Raise the trace of weight (row, a) to at least ``e`` (replacing traces)."""
    return set_flat_trace(learner, row * cfg[C_ACTIONS] + a, e)


@hot
def set_flat_trace(learner, flat, e):  # type: ignore[no-untyped-def]
    """Raise the trace of the weight at flat index ``flat`` to at least ``e``."""
    pos = learner.tr_pos[flat]
    if pos == EMPTY:
        pos = learner.counters[LIVE_TRACES]
        if pos >= learner.tr_index.size:
            return FAILED
        learner.tr_index[pos] = flat
        learner.tr_e[pos] = e
        learner.tr_pos[flat] = pos
        learner.counters[LIVE_TRACES] = pos + 1
    elif learner.tr_e[pos] < e:
        learner.tr_e[pos] = e
    return OK


@hot
def mark_traces(learner, cache, cfg, s, a, e, rows, cbs):  # type: ignore[no-untyped-def]
    """Set the traces of every weight (s, a) activates to max(current, e)."""
    n = active_rows(cache, cfg, s, rows, cbs)
    if n < 0:
        return FAILED
    for i in range(n):
        if set_trace(learner, cfg, rows[i], a, e) != OK:
            return FAILED
    return OK


@hot
def apply_traces(learner, step):  # type: ignore[no-untyped-def]
    """w += step * e for every traced weight.

    The flat view saves two integer divisions per trace; tile coding keeps thousands alive.
    """
    flat_q = learner.flat_q
    for i in range(learner.counters[LIVE_TRACES]):
        flat_q[learner.tr_index[i]] += step * learner.tr_e[i]
    learner.counters[WEIGHT_UPDATES] += learner.counters[LIVE_TRACES]


@hot
def decay_traces(learner, factor, cutoff):  # type: ignore[no-untyped-def]
    """Multiply every trace by ``factor``, dropping those below ``cutoff``; 0 cuts them all."""
    kept = 0
    for i in range(learner.counters[LIVE_TRACES]):
        flat = learner.tr_index[i]
        e = learner.tr_e[i] * factor
        if e >= cutoff and factor > 0.0:
            learner.tr_e[kept] = e
            if kept != i:  # a trace that stays where it is keeps its position: no random write
                learner.tr_index[kept] = flat
                learner.tr_pos[flat] = kept
            kept += 1
        else:
            learner.tr_pos[flat] = EMPTY
    learner.counters[LIVE_TRACES] = kept


@hot
def td_error(learner, cache, cfg, par, s, a, reward, s2, terminal, vals, rows, cbs):  # type: ignore[no-untyped-def]
    """(ok, delta): reward + gamma max Q(s2) - Q(s, a), not bootstrapped when terminal; not ok
    if a hook failed."""
    q_sa = weight(learner, cache, cfg, s, a, rows, cbs)
    target = reward
    if not terminal:
        target += par[P_GAMMA] * best_value(learner, cache, cfg, s2, vals, rows, cbs)
    if math.isnan(target + q_sa):
        return False, 0.0
    return True, target - q_sa


@hot
def credit(learner, cache, cfg, s, a, sigma, alpha, delta, traced, rows, cbs):  # type: ignore[no-untyped-def]
    """The pair (s, a)'s share of an update: its trace raised to sigma, or alpha * sigma * delta."""
    if traced:
        return mark_traces(learner, cache, cfg, s, a, sigma, rows, cbs)
    return add_to(learner, cache, cfg, s, a, alpha * sigma * delta, rows, cbs)


@hot
def td_update(learner, cache, cfg, par, s, a, reward, s2, terminal, vals, rows, cbs):  # type: ignore[no-untyped-def]
    """One Q-learning (or QS, or Watkins) update for the experience (s, a, reward, s2).

    delta is computed once; QS spreads alpha * sigma * delta to the similar pairs, or with
    traces raises their traces to sigma. Returns OK or FAILED.
    """
    n_actions = cfg[C_ACTIONS]
    ok, delta = td_error(learner, cache, cfg, par, s, a, reward, s2, terminal, vals, rows, cbs)
    if not ok:
        return FAILED
    alpha = par[P_ALPHA]
    traced = par[P_LAMBDA] > 0.0
    # The pair taken is credited in full: sigma 1 (alpha * 1.0 * delta is alpha * delta exactly).
    if credit(learner, cache, cfg, s, a, 1.0, alpha, delta, traced, rows, cbs) != OK:
        return FAILED
    if cfg[C_SIMILAR]:
        keys, sigmas, off, n = similar_pairs(cache, cfg, s, a, cbs)
        if n < 0:
            return FAILED
        if cfg[C_MODE] == RAW:
            return spread_raw(learner, keys, sigmas, off, n, alpha, delta, traced)
        for j in range(off, off + n):
            s3, a3 = keys[j] // n_actions, keys[j] % n_actions
            if credit(learner, cache, cfg, s3, a3, sigmas[j], alpha, delta, traced, rows, cbs) != OK:
                return FAILED
    if traced:
        apply_traces(learner, alpha * delta)
    return OK


@hot
def spread_raw(learner, keys, sigmas, off, n, alpha, delta, traced):  # type: ignore[no-untyped-def]
    """QS in RAW mode: each similar pair's weight (its key is its flat index) gets
    alpha * sigma * delta, or its trace raised to sigma and then every trace applied.

    The flat keys need no division by the action count (a runtime value, so a real integer
    division, two per pair), and the pairs' rows are far apart: their loads overlap.
    """
    for j in range(off, off + n):
        prefetch_row(learner.flat_q, keys[j])
    for j in range(off, off + n):
        if traced:
            if set_flat_trace(learner, keys[j], sigmas[j]) != OK:
                return FAILED
        else:
            learner.flat_q[keys[j]] += alpha * sigmas[j] * delta
            learner.counters[WEIGHT_UPDATES] += 1
    if traced:
        apply_traces(learner, alpha * delta)
    return OK


@hot
def shaped_reward(cache, cfg, s, a, s2, reward, cbs):  # type: ignore[no-untyped-def]
    """Reward plus the participant's shaping when the agent has one (NaN on failure)."""
    if cfg[C_SHAPING]:
        return reward + shaping_value(cache, cfg, s, a, s2, cbs)
    return reward


@hot
def after_choice(learner, par, greedy):  # type: ignore[no-untyped-def]
    """Watkins's rule once the next action is chosen: decay traces if greedy, else cut."""
    if par[P_LAMBDA] > 0.0:
        factor = par[P_GAMMA] * par[P_LAMBDA] if greedy else 0.0
        decay_traces(learner, factor, par[P_CUTOFF])


@hot
def clear_traces(learner):  # type: ignore[no-untyped-def]
    """Drop every trace (end of an episode)."""
    decay_traces(learner, 0.0, 1.0)


@hot
def cache_full(cache, learners):  # type: ignore[no-untyped-def]
    """Whether a table could overflow in the next iteration."""
    shaping, similar, pairs, tiles = short_of_room(cache, learners)
    return shaping or similar or pairs or tiles

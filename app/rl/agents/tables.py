"""The arrays a compiled run works on: each learner's weights and traces, and the hook cache.

Everything is a plain numpy array so the compiled loops take them as arguments and cache
to disk. Sparse tables are open-addressing hash tables (key -1 means empty); they grow
between iterations, when the loop returns ``GROW`` (see ``short_of_room``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from app.rl.agents.config import LearnerConfig
from app.rl.agents.jit import hot, loop
from app.rl.agents.slots import Slots

MAX_PAIRS = 1024
"""Most similar pairs one call of ``similar`` may return."""
MAX_TILES = 256
"""Most tiles one call of ``tiles`` may return."""
TILE_CAPACITY = 1 << 18
"""Most distinct tiles a tile-coding agent may use."""
TRACE_CAPACITY = 1 << 18
"""Most eligibility traces alive at once."""
EMPTY = -1

# Callbacks write their answers into these; one set per process is enough, since a
# callback's answer is copied into the cache before the next callback. Compiled
# participant functions bake in their addresses.
SCRATCH_KEY = np.zeros(MAX_PAIRS, dtype=np.int64)
SCRATCH_SIGMA = np.zeros(MAX_PAIRS, dtype=np.float64)
FAULT_SLOTS = Slots(np.int64, ("failed", "callback", "state", "action", "next_state"))
"""A failed callback: whether one failed, which one (a CALLBACK_SLOTS index), its arguments."""
FAULT_FAILED = FAULT_SLOTS.index("failed")
FAULT_CALLBACK = FAULT_SLOTS.index("callback")
FAULT_STATE = FAULT_SLOTS.index("state")
FAULT_ACTION = FAULT_SLOTS.index("action")
FAULT_NEXT_STATE = FAULT_SLOTS.index("next_state")
FAULT = FAULT_SLOTS.zeros()

# Modes of how a state maps to weights.
RAW, ABSTRACT, TILES = 0, 1, 2

COUNTER_SLOTS = Slots(np.int64, ("live_traces", "weight_updates"))
"""A learner's counters: eligibility traces alive now, weight updates so far."""
LIVE_TRACES = COUNTER_SLOTS.index("live_traces")
WEIGHT_UPDATES = COUNTER_SLOTS.index("weight_updates")


class Learner(NamedTuple):
    """One learner's weights and eligibility traces."""

    q: np.ndarray  # float64 [rows, actions]
    flat_q: np.ndarray  # the same weights as one row (index row * actions + action)
    tr_index: np.ndarray  # int64 [TRACE_CAPACITY]: flat weight index row * actions + action
    tr_e: np.ndarray  # float64 [TRACE_CAPACITY]
    tr_pos: np.ndarray  # int32 [rows * actions]: position in tr_index, or -1
    counters: np.ndarray  # int64 COUNTER_SLOTS


class HookCache(NamedTuple):
    """The participant functions' answers, filled lazily, shared by a run's learners."""

    row_of: np.ndarray  # int64 [states]: abstract row of a state, -1 unknown
    tile_off: np.ndarray  # int64 [states]: offset of a state's tiles in tile_pool, -1 unknown
    tile_pool: np.ndarray  # int64: count, then the tile ids
    shape_keys: np.ndarray  # int64 hash keys (s * A + a) * S + s2
    shape_vals: np.ndarray  # float64 shaping values
    sim_keys: np.ndarray  # int64 hash keys s * A + a
    sim_off: np.ndarray  # int64 offset of the pairs in the pools
    sim_count: np.ndarray  # int64 number of pairs
    pair_key: np.ndarray  # int64 pool: s2 * A + a2
    pair_sigma: np.ndarray  # float64 pool: sigma
    used: np.ndarray  # int64 USED_SLOTS
    scratch_key: np.ndarray  # int64 [MAX_PAIRS]: callbacks write their answers here
    scratch_sigma: np.ndarray  # float64 [MAX_PAIRS]
    fault: np.ndarray  # int64 FAULT_SLOTS: FAULT


USED_SLOTS = Slots(np.int64, ("shape_entries", "similar_entries", "pair_pool", "tile_pool"))
"""How full the cache's tables are: shaping and similar entries, pair and tile pool used."""
USED_SHAPE = USED_SLOTS.index("shape_entries")
USED_SIM = USED_SLOTS.index("similar_entries")
USED_POOL = USED_SLOTS.index("pair_pool")
USED_TILES = USED_SLOTS.index("tile_pool")


def big_array(shape: tuple[int, ...], dtype: type, fill: float = 0) -> np.ndarray:
    """An array the kernel may serve with huge pages, its zeros left untouched until used.

    The learners' tables are large (Pursuit: 92 MB each) and read at random; with 4 KiB
    pages nearly every read also misses the TLB. numpy asks for transparent huge pages for
    any allocation of 4 MiB or more (a private mapping; a shared one, as ``mmap.mmap(-1, n)``
    makes, gets none), and ``np.zeros`` maps fresh zero pages instead of writing them.
    """
    if fill == 0:
        return np.zeros(shape, dtype=dtype)
    return np.full(shape, fill, dtype=dtype)


def new_learner(rows: int, actions: int, config: LearnerConfig) -> Learner:
    """Weights set to q_init; trace arrays only when the learner uses traces."""
    traced = config.lam > 0
    capacity = TRACE_CAPACITY if traced else 1
    q = big_array((rows, actions), np.float64, config.q_init)
    return Learner(
        q=q,
        flat_q=q.reshape(-1),
        tr_index=np.zeros(capacity, dtype=np.int64),
        tr_e=np.zeros(capacity, dtype=np.float64),
        tr_pos=big_array((rows * actions if traced else 1,), np.int32, EMPTY),
        counters=COUNTER_SLOTS.zeros(),
    )


def grown_learner(learner: Learner, rows: int, config: LearnerConfig) -> Learner:
    """A copy with ``rows`` rows of weights (the new ones at q_init), its traces kept."""
    old_rows, actions = learner.q.shape
    if rows < old_rows:
        raise ValueError(f"a learner grows, it does not shrink ({old_rows} rows to {rows})")
    bigger = new_learner(rows, actions, config)
    bigger.q[:old_rows] = learner.q
    bigger.tr_index[:] = learner.tr_index
    bigger.tr_e[:] = learner.tr_e
    if learner.tr_pos.size > 1:  # a traced learner: a position per weight
        bigger.tr_pos[: learner.tr_pos.size] = learner.tr_pos
    bigger.counters[:] = learner.counters
    return bigger


def new_cache(states: int, mode: int, shaping: bool, similar: bool) -> HookCache:
    """Empty caches, sized for what the agent's hooks need."""
    return HookCache(
        row_of=np.full(states if mode == ABSTRACT else 1, EMPTY, dtype=np.int64),
        tile_off=np.full(states if mode == TILES else 1, EMPTY, dtype=np.int64),
        tile_pool=np.zeros(1 << 16 if mode == TILES else 1, dtype=np.int64),
        shape_keys=np.full(1 << 16 if shaping else 2, EMPTY, dtype=np.int64),
        shape_vals=np.zeros(1 << 16 if shaping else 2, dtype=np.float64),
        sim_keys=np.full(1 << 14 if similar else 2, EMPTY, dtype=np.int64),
        sim_off=np.zeros(1 << 14 if similar else 2, dtype=np.int64),
        sim_count=np.zeros(1 << 14 if similar else 2, dtype=np.int64),
        pair_key=np.zeros(1 << 16 if similar else 1, dtype=np.int64),
        pair_sigma=np.zeros(1 << 16 if similar else 1, dtype=np.float64),
        used=USED_SLOTS.zeros(),
        scratch_key=SCRATCH_KEY,
        scratch_sigma=SCRATCH_SIGMA,
        fault=FAULT,
    )


@loop
def probe(keys: np.ndarray, key: int) -> int:
    """The index holding ``key``, or the empty index where it belongs (linear probing)."""
    mask = keys.size - 1
    i = ((key * 0x9E3779B97F4A7C15) >> 17) & mask
    while keys[i] != EMPTY and keys[i] != key:
        i = (i + 1) & mask
    return i


@loop
def rehash(old_keys: np.ndarray, old_vals: tuple, new_keys: np.ndarray, new_vals: tuple) -> None:
    """Move every entry of one table into a larger one."""
    for j in range(old_keys.size):
        key = old_keys[j]
        if key != EMPTY:
            i = probe(new_keys, key)
            new_keys[i] = key
            for k in range(len(old_vals)):
                new_vals[k][i] = old_vals[k][j]


@hot
def short_of_room(cache, learners):  # type: ignore[no-untyped-def]
    """Which of the shaping table, similar table, pair pool and tile pool (in the order of
    USED_SLOTS) one more iteration of ``learners`` could overflow (hash tables stay at most
    half full)."""
    used = cache.used
    return (
        cache.shape_keys.size > 2 and 2 * (used[USED_SHAPE] + 2 * learners) > cache.shape_keys.size,
        cache.sim_keys.size > 2 and 2 * (used[USED_SIM] + 2 * learners) > cache.sim_keys.size,
        cache.pair_key.size > 1 and used[USED_POOL] + pool_reserve(learners) > cache.pair_key.size,
        cache.tile_pool.size > 1 and used[USED_TILES] + tile_reserve(learners) > cache.tile_pool.size,
    )


@hot
def pool_reserve(learners):  # type: ignore[no-untyped-def]
    """Pair-pool entries one iteration may add."""
    return 2 * learners * MAX_PAIRS


@hot
def tile_reserve(learners):  # type: ignore[no-untyped-def]
    """Tile-pool entries one iteration may add (a count and the tiles, per state looked up)."""
    return 4 * learners * (MAX_TILES + 1)


def grown(cache: HookCache, learners: int) -> HookCache:
    """A copy of the cache with each table that is short of room doubled (or more)."""
    flags = short_of_room(cache, learners)
    parts = cache._asdict()
    if flags[USED_SHAPE]:
        parts.update(_grow_hash(cache.shape_keys, (cache.shape_vals,), ("shape_vals",)))
        parts["shape_keys"] = parts.pop("keys")
    if flags[USED_SIM]:
        grown_sim = _grow_hash(cache.sim_keys, (cache.sim_off, cache.sim_count), ("sim_off", "sim_count"))
        parts.update(grown_sim)
        parts["sim_keys"] = parts.pop("keys")
    if flags[USED_POOL]:
        need = int(cache.used[USED_POOL]) + pool_reserve(learners)
        parts["pair_key"] = _grow_pool(cache.pair_key, need)
        parts["pair_sigma"] = _grow_pool(cache.pair_sigma, need)
    if flags[USED_TILES]:
        need = int(cache.used[USED_TILES]) + tile_reserve(learners)
        parts["tile_pool"] = _grow_pool(cache.tile_pool, need)
    return HookCache(**parts)


def _grow_hash(
    keys: np.ndarray, vals: tuple[np.ndarray, ...], names: tuple[str, ...]
) -> dict[str, np.ndarray]:
    """A hash table twice the size with every entry moved over."""
    new_keys = np.full(keys.size * 2, EMPTY, dtype=np.int64)
    new_vals = tuple(np.zeros(keys.size * 2, dtype=v.dtype) for v in vals)
    rehash(keys, vals, new_keys, new_vals)
    return {"keys": new_keys, **dict(zip(names, new_vals, strict=True))}


def _grow_pool(pool: np.ndarray, need: int) -> np.ndarray:
    """A pool with room for at least ``need`` entries, the old ones kept."""
    size = pool.size
    while size < need:
        size *= 2
    new = np.zeros(size, dtype=pool.dtype)
    new[: pool.size] = pool
    return new

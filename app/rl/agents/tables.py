"""The arrays a compiled run works on: each learner's weights and traces, and the hook cache.

Everything is a plain numpy array so the compiled loops take them as arguments and cache
to disk. Sparse tables are open-addressing hash tables (key -1 means empty); they grow
between iterations, when the loop returns ``GROW`` (see ``short_of_room``).
"""

from __future__ import annotations

import mmap
from typing import NamedTuple

import numpy as np

from app.rl.agents.config import LearnerConfig
from app.rl.agents.jit import hot, loop, top
from app.rl.agents.slots import Slots

MAX_PAIRS = 1024
"""Most similar pairs one call of ``similar`` may return."""
MAX_TILES = 256
"""Most tiles one call of ``tiles`` may return."""
TILE_CAPACITY = 1 << 18
"""Most distinct tiles a tile-coding agent may use."""
TRACE_CAPACITY = 1 << 18
"""Most eligibility traces alive at once."""
MAX_KEY_WORDS = 8
"""Most integers in one tile key of a compiled ``tiles`` (longer keys keep the Python path)."""
SCALAR_KEY = -1
"""The length word of a tile key that is a single integer, not a tuple (5 and (5,) differ)."""
EMPTY = -1
HUGE_PAGE = 2 << 20

# Callbacks write their answers into these; one set per process is enough, since a
# callback's answer is copied into the cache before the next callback. Compiled
# participant functions bake in their addresses.
SCRATCH_KEY = np.zeros(MAX_PAIRS, dtype=np.int64)
SCRATCH_SIGMA = np.zeros(MAX_PAIRS, dtype=np.float64)
SCRATCH_WORDS = np.zeros(MAX_TILES * (1 + MAX_KEY_WORDS), dtype=np.int64)
"""A compiled ``tiles`` writes its keys here, each as its length word and its integers."""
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
    flat_q: np.ndarray  # float64 [rows * actions]: q by flat index (traces index it so, no division)
    tr_index: np.ndarray  # int64 [TRACE_CAPACITY]: flat weight index row * actions + action
    tr_e: np.ndarray  # float64 [TRACE_CAPACITY]
    tr_pos: np.ndarray  # int32 [rows * actions]: position in tr_index, or -1
    counters: np.ndarray  # int64 COUNTER_SLOTS


class HookCache(NamedTuple):
    """The participant functions' answers, filled lazily, shared by a run's learners."""

    row_of: np.ndarray  # int64 [states]: abstract row of a state, -1 unknown
    tile_off: np.ndarray  # int64 [states]: offset of a state's tiles in tile_pool, -1 unknown
    tile_pool: np.ndarray  # int64: count, then the tile ids
    tile_slots: np.ndarray  # int64 hash table of a compiled tiles' keys: the tile id, -1 empty
    tile_start: np.ndarray  # int64 [TILE_CAPACITY + 1]: where tile id's key starts in tile_words
    tile_words: np.ndarray  # int64 pool: each key's length word and integers, by tile id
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
    scratch_words: np.ndarray  # int64: a compiled tiles writes its keys here
    fault: np.ndarray  # int64 FAULT_SLOTS: FAULT


USED_SLOTS = Slots(np.int64, ("shape_entries", "similar_entries", "pair_pool", "tile_pool", "tile_keys"))
"""How full the cache's tables are: shaping and similar entries, pair and tile pool used,
distinct keys of a compiled ``tiles`` (their table has room for TILE_CAPACITY, never grows)."""
USED_SHAPE = USED_SLOTS.index("shape_entries")
USED_SIM = USED_SLOTS.index("similar_entries")
USED_POOL = USED_SLOTS.index("pair_pool")
USED_TILES = USED_SLOTS.index("tile_pool")
USED_TILE_KEYS = USED_SLOTS.index("tile_keys")


def big_array(shape: tuple[int, ...], dtype: type, fill: float = 0) -> np.ndarray:
    """An array backed by an anonymous mapping the kernel may serve with huge pages.

    The learners' tables are large (Pursuit: 92 MB each) and read at random; with 4 KiB
    pages nearly every read also misses the TLB.
    """
    size = int(np.prod(shape)) * np.dtype(dtype).itemsize
    if size < HUGE_PAGE:
        return np.full(shape, fill, dtype=dtype)
    mapping = mmap.mmap(-1, size)
    if hasattr(mmap, "MADV_HUGEPAGE"):
        mapping.madvise(mmap.MADV_HUGEPAGE)
    array: np.ndarray = np.frombuffer(mapping, dtype=dtype).reshape(shape)
    if fill:
        array.fill(fill)
    return array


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


def new_cache(states: int, mode: int, shaping: bool, similar: bool, native_tiles: bool = False) -> HookCache:
    """Empty caches, sized for what the agent's hooks need.

    A compiled ``tiles`` numbers its keys in the loop, in a table sized for TILE_CAPACITY
    keys (np.zeros leaves the pages it never touches unbacked).
    """
    return HookCache(
        row_of=np.full(states if mode == ABSTRACT else 1, EMPTY, dtype=np.int64),
        tile_off=np.full(states if mode == TILES else 1, EMPTY, dtype=np.int64),
        tile_pool=np.zeros(1 << 16 if mode == TILES else 1, dtype=np.int64),
        tile_slots=np.full(2 * TILE_CAPACITY if native_tiles else 1, EMPTY, dtype=np.int64),
        tile_start=np.zeros(TILE_CAPACITY + 1 if native_tiles else 1, dtype=np.int64),
        tile_words=np.zeros(TILE_CAPACITY * (1 + MAX_KEY_WORDS) if native_tiles else 1, dtype=np.int64),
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
        scratch_words=SCRATCH_WORDS,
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


@hot
def key_length(words, at):  # type: ignore[no-untyped-def]
    """Integers in the tile key whose length word is at ``words[at]``."""
    n = words[at]
    return 1 if n == SCALAR_KEY else n


@hot
def same_key(a, a_at, b, b_at):  # type: ignore[no-untyped-def]
    """Whether two stored tile keys (length word, then integers) are equal."""
    if a[a_at] != b[b_at]:
        return False
    for k in range(1, 1 + key_length(a, a_at)):  # noqa: SIM110 (no generators in compiled helpers)
        if a[a_at + k] != b[b_at + k]:
            return False
    return True


@hot
def tile_id(cache, words, at):  # type: ignore[no-untyped-def]
    """The id of the tile key at ``words[at]``, numbered in order of first sight as the
    Python bridge numbers them; -1 once TILE_CAPACITY keys are taken."""
    h = words[at]
    for k in range(1, 1 + key_length(words, at)):
        h = (h ^ words[at + k]) * 0x100000001B3
    slots = cache.tile_slots
    mask = slots.size - 1
    i = ((h * 0x9E3779B97F4A7C15) >> 17) & mask
    while slots[i] != EMPTY:
        if same_key(cache.tile_words, cache.tile_start[slots[i]], words, at):
            return slots[i]
        i = (i + 1) & mask
    new = cache.used[USED_TILE_KEYS]
    if new >= TILE_CAPACITY:
        return -1
    start = cache.tile_start[new]
    for k in range(1 + key_length(words, at)):
        cache.tile_words[start + k] = words[at + k]
    cache.tile_start[new + 1] = start + 1 + key_length(words, at)
    slots[i] = new
    cache.used[USED_TILE_KEYS] = new + 1
    return new


@hot
def insert_sorted(rows, n, row):  # type: ignore[no-untyped-def]
    """Insert ``row`` into the sorted ``rows[:n]`` unless it is there; the new count."""
    i = n
    while i > 0 and rows[i - 1] > row:
        i -= 1
    if i > 0 and rows[i - 1] == row:
        return n
    for j in range(n, i, -1):
        rows[j] = rows[j - 1]
    rows[i] = row
    return n + 1


@top  # not inlined: it runs once per new state, and its loops inlined at every use of a
# state's rows made the domains' loops take minutes to compile
def number_tiles(cache, n_keys, rows):  # type: ignore[no-untyped-def]
    """The distinct ids of the ``n_keys`` keys in the scratch words, sorted into ``rows``
    (as the bridge's sorted set); their count, or -1 if the keys overflow TILE_CAPACITY."""
    words = cache.scratch_words
    at = 0
    n = 0
    for _ in range(n_keys):
        row = tile_id(cache, words, at)
        if row < 0:
            return -1
        n = insert_sorted(rows, n, row)
        at += 1 + key_length(words, at)
    return n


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

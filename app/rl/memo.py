"""A run's record of its hooks' answers, and the trusted replay that scores the run from it.

Participant code runs in the process that trains the agent, so nothing that process reports
can be trusted: the code can rebind the engine, patch numpy or write the tables. But the
participant's functions are pure and the engine already keeps each distinct answer in its
hook cache, so that cache is the whole of what the participant contributes to a repetition.
A run that records (``memoise``) keeps every answer there, and after each repetition sends
the cache, compacted, as a ``Memo``. A process that never ran participant code rebuilds the
cache from the memo (checking every value is one the contract allows), and replays the
repetition from the same seed with no hooks at all: an answer the memo lacks stops the
replay (``MemoError``); otherwise the replay's curve is the run's true curve, and a
reported curve that differs from it was forged.

The memo's wire form, after ``MAGIC``: per repetition, its index as one little-endian int64,
then each of ``FIELDS`` as an int64 count followed by that many 8-byte values.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, fields
from typing import BinaryIO

import numpy as np

from app.rl.agents.tables import (
    ABSTRACT,
    EMPTY,
    MAX_PAIRS,
    MAX_TILES,
    TILE_CAPACITY,
    TILES,
    USED_POOL,
    USED_SHAPE,
    USED_SIM,
    USED_TILES,
    HookCache,
    new_cache,
    rehash,
)
from app.rl.domains.registry import DomainSpec

MAGIC = b"SASSLAB-MEMO-2\n"
ROOM = 1 << 16
"""Spare room in a rebuilt pool, so that the replay's first iteration need not grow it."""


class MemoError(Exception):
    """A memo that cannot score the run: unreadable, outside the contract, or incomplete."""


@dataclass
class Memo:
    """Every distinct answer of a repetition's hooks, as the engine's cache holds them."""

    repetition: int
    row_states: np.ndarray
    row_values: np.ndarray
    tile_states: np.ndarray
    tile_offsets: np.ndarray
    tile_pool: np.ndarray
    shape_keys: np.ndarray
    shape_values: np.ndarray
    sim_keys: np.ndarray
    sim_offsets: np.ndarray
    sim_counts: np.ndarray
    pair_keys: np.ndarray
    pair_sigmas: np.ndarray
    shape_next: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """The next state of each shaping answer, where ``shape_keys`` cannot hold it (Mario's;
    ``app.rl.domains.mario.memo``); empty for the dense domains."""

    @property
    def nbytes(self) -> int:
        """The memo's size on the wire (near enough)."""
        return sum(getattr(self, name).nbytes + 8 for name in FIELDS) + 8


FIELDS = tuple(f.name for f in fields(Memo) if f.name != "repetition")
FLOAT_FIELDS = frozenset({"shape_values", "pair_sigmas"})


def memo_of(cache: HookCache, repetition: int) -> Memo:
    """The cache's answers, compacted: only what was filled in."""
    rows = np.flatnonzero(cache.row_of != EMPTY) if cache.row_of.size > 1 else _none()
    tiles = np.flatnonzero(cache.tile_off != EMPTY) if cache.tile_off.size > 1 else _none()
    shaped = cache.shape_keys != EMPTY
    similar = cache.sim_keys != EMPTY
    return Memo(
        repetition=repetition,
        row_states=rows,
        row_values=cache.row_of[rows],
        tile_states=tiles,
        tile_offsets=cache.tile_off[tiles],
        tile_pool=cache.tile_pool[: int(cache.used[USED_TILES])],
        shape_keys=cache.shape_keys[shaped],
        shape_values=cache.shape_vals[shaped],
        sim_keys=cache.sim_keys[similar],
        sim_offsets=cache.sim_off[similar],
        sim_counts=cache.sim_count[similar],
        pair_keys=cache.pair_key[: int(cache.used[USED_POOL])],
        pair_sigmas=cache.pair_sigma[: int(cache.used[USED_POOL])],
    )


def _none() -> np.ndarray:
    return np.zeros(0, dtype=np.int64)


def write_memo(out: BinaryIO, memo: Memo) -> None:
    """One repetition's memo in its wire form (``MAGIC`` goes first, once, by ``start_memo``)."""
    out.write(np.int64(memo.repetition).tobytes())
    for name in FIELDS:
        array: np.ndarray = np.ascontiguousarray(getattr(memo, name), dtype=_dtype(name))
        out.write(np.int64(array.size).tobytes())
        out.write(array.data.cast("B"))
    out.flush()


def start_memo(out: BinaryIO) -> None:
    """The wire form's header."""
    out.write(MAGIC)
    out.flush()


def _dtype(name: str) -> type:
    return np.float64 if name in FLOAT_FIELDS else np.int64


def read_memos(source: BinaryIO, size: int) -> Iterator[Memo]:
    """The memos of a wire form of ``size`` bytes, one repetition at a time; MemoError if it is not one."""
    if source.read(len(MAGIC)) != MAGIC:
        raise MemoError("the run sent no record of its functions' answers")
    left = size - len(MAGIC)
    while left:
        repetition = _read_array(source, np.int64, 1, left)
        left -= 8
        arrays: dict[str, np.ndarray] = {}
        for name in FIELDS:
            count = int(_read_array(source, np.int64, 1, left)[0])
            left -= 8
            if count < 0 or count * 8 > left:
                raise MemoError(f"the record's {name} claims {count} values; {left // 8} are left")
            arrays[name] = _read_array(source, _dtype(name), count, left)
            left -= count * 8
        yield Memo(repetition=int(repetition[0]), **arrays)


def _read_array(source: BinaryIO, dtype: type, count: int, left: int) -> np.ndarray:
    """``count`` values read from ``source``; MemoError if fewer remain."""
    if count * 8 > left:
        raise MemoError("the record ends early")
    data = source.read(count * 8)
    if len(data) != count * 8:
        raise MemoError("the record ends early")
    return np.frombuffer(data, dtype=dtype).copy()


@dataclass(frozen=True)
class CacheShape:
    """What a rebuilt cache must look like: the domain's sizes and the agent's tables."""

    states: int
    actions: int
    learners: int
    mode: int
    shaping: bool
    similar: bool

    @classmethod
    def of(cls, domain: DomainSpec, mode: int, shaping: bool, similar: bool) -> CacheShape:
        return cls(domain.n_states, domain.n_actions, domain.learners, mode, shaping, similar)


def cache_from_memo(memo: Memo, shape: CacheShape) -> HookCache:
    """A hook cache holding exactly the memo's answers, each checked against the contract."""
    check_memo(memo, shape)
    cache = new_cache(shape.states, shape.mode, shape.shaping, shape.similar)
    parts = cache._asdict()
    if shape.mode == ABSTRACT:
        parts["row_of"][memo.row_states] = memo.row_values
    if shape.mode == TILES:
        parts["tile_off"][memo.tile_states] = memo.tile_offsets
        parts["tile_pool"] = _pool(memo.tile_pool, cache.tile_pool.size)
    if shape.shaping:
        keys, (values,) = _hash_table(memo.shape_keys, (memo.shape_values,), cache.shape_keys.size)
        parts.update(shape_keys=keys, shape_vals=values)
    if shape.similar:
        keys, (offsets, counts) = _hash_table(
            memo.sim_keys, (memo.sim_offsets, memo.sim_counts), cache.sim_keys.size
        )
        parts.update(sim_keys=keys, sim_off=offsets, sim_count=counts)
        parts["pair_key"] = _pool(memo.pair_keys, cache.pair_key.size)
        parts["pair_sigma"] = _pool(memo.pair_sigmas, cache.pair_sigma.size)
    used = cache.used.copy()
    used[USED_TILES] = memo.tile_pool.size
    used[USED_SHAPE] = memo.shape_keys.size
    used[USED_SIM] = memo.sim_keys.size
    used[USED_POOL] = memo.pair_keys.size
    parts["used"] = used
    return HookCache(**parts)


def _hash_table(
    keys: np.ndarray, values: tuple[np.ndarray, ...], least: int
) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """An open-addressing table of the keys (at most a quarter full), as the engine probes it."""
    size = max(least, 1 << int(4 * keys.size + 16).bit_length())
    table = np.full(size, EMPTY, dtype=np.int64)
    columns = tuple(np.zeros(size, dtype=v.dtype) for v in values)
    rehash(keys, values, table, columns)
    return table, columns


def _pool(used: np.ndarray, least: int) -> np.ndarray:
    """A pool holding ``used`` with room to grow."""
    pool = np.zeros(max(least, used.size + ROOM), dtype=used.dtype)
    pool[: used.size] = used
    return pool


def check_memo(memo: Memo, shape: CacheShape) -> None:
    """MemoError unless every answer is one the engine could have stored."""
    pairs = shape.states * shape.actions
    _lengths_match(memo)
    if shape.mode == ABSTRACT:
        _within("row_states", memo.row_states, 0, shape.states, distinct=True)
        _within("row_values", memo.row_values, 0, shape.states)
    elif memo.row_states.size:
        raise MemoError("the record has abstract states for an agent without abstraction")
    if shape.mode == TILES:
        _within("tile_states", memo.tile_states, 0, shape.states, distinct=True)
        _check_tiles(memo.tile_offsets, memo.tile_pool)
    elif memo.tile_states.size or memo.tile_pool.size:
        raise MemoError("the record has tiles for an agent without tile coding")
    if shape.shaping:
        _within("shape_keys", memo.shape_keys, 0, pairs * shape.states, distinct=True)
        if not np.isfinite(memo.shape_values).all():
            raise MemoError("the record has a shaping value that is not a finite number")
    elif memo.shape_keys.size:
        raise MemoError("the record has shaping values for an agent without shaping")
    if memo.shape_next.size:
        raise MemoError("the record has next states of a domain whose shaping keys hold them")
    if shape.similar:
        _check_similar(memo, pairs)
    elif memo.sim_keys.size or memo.pair_keys.size:
        raise MemoError("the record has similar pairs for an agent without similarity")


def _lengths_match(memo: Memo) -> None:
    """Parallel arrays have the same length."""
    for group in (
        ("row_states", "row_values"),
        ("tile_states", "tile_offsets"),
        ("shape_keys", "shape_values"),
        ("sim_keys", "sim_offsets", "sim_counts"),
        ("pair_keys", "pair_sigmas"),
    ):
        if len({getattr(memo, name).size for name in group}) != 1:
            raise MemoError(f"the record's {' and '.join(group)} differ in length")


def _within(name: str, values: np.ndarray, low: int, high: int, distinct: bool = False) -> None:
    """Every value in [low, high), and (if ``distinct``) none repeated."""
    if values.size and (values.min() < low or values.max() >= high):
        raise MemoError(f"the record's {name} go outside {low}..{high - 1}")
    if distinct and np.unique(values).size != values.size:
        raise MemoError(f"the record's {name} repeat")


def _check_tiles(offsets: np.ndarray, pool: np.ndarray) -> None:
    """Each state's tiles: a count in 1..MAX_TILES, then that many tile rows, inside the pool."""
    _within("tile_offsets", offsets, 0, max(pool.size, 1))
    counts = pool[offsets] if offsets.size else offsets
    _within("tile counts", counts, 1, MAX_TILES + 1)
    if offsets.size and (offsets + counts).max() >= pool.size:
        raise MemoError("the record's tiles run past the end of its pool")
    _within("tile rows", pool[_spans(offsets + 1, counts)], 0, TILE_CAPACITY)


def _check_similar(memo: Memo, pairs: int) -> None:
    """Each (state, action)'s pairs: inside the pool, keys of real pairs, sigmas in [0, 1]."""
    _within("similar keys", memo.sim_keys, 0, pairs, distinct=True)
    _within("similar counts", memo.sim_counts, 0, MAX_PAIRS + 1)
    _within("similar offsets", memo.sim_offsets, 0, memo.pair_keys.size + 1)
    if memo.sim_keys.size and (memo.sim_offsets + memo.sim_counts).max() > memo.pair_keys.size:
        raise MemoError("the record's similar pairs run past the end of its pool")
    _within("similar pairs", memo.pair_keys, 0, pairs)
    sigmas = memo.pair_sigmas
    if sigmas.size and not (np.isfinite(sigmas).all() and sigmas.min() >= 0.0 and sigmas.max() <= 1.0):
        raise MemoError("the record has a sigma outside [0, 1]")


def _spans(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The indices start, start + 1, ... start + count - 1 of every span, in order."""
    total = int(counts.sum())
    firsts = np.repeat(starts - np.cumsum(counts) + counts, counts)
    return firsts + np.arange(total)


MemoSource = Callable[[int], HookCache]
"""The cache a replay's repetition starts from, by repetition index."""

"""A participant's ``tiles`` compiled, numbering its tile keys exactly as the Python bridge does.

The Python bridge gives each distinct tile key the next row (0, 1, 2, ... in the order the
keys are first seen) and answers a state with its distinct rows, sorted. The compiled form
keeps the same numbering in a table of its own: an open-addressing hash table of the keys
(tuples of up to ``MAX_KEY_WIDTH`` integers) and their rows. Each trainer has its own table
(``TileTable``); the compiled callback reads the active table's arrays through a small block
of addresses that the trainer sets before each call of the loop (``TileTable.activate``), so
two trainers of one participant's file never share their numbering.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np
from numba import types as nbt

from app.rl.agents.callbacks import as_int64_pointer
from app.rl.agents.jit import loop
from app.rl.agents.tables import EMPTY, MAX_TILES, SCRATCH_KEY, TILE_CAPACITY

MAX_KEY_WIDTH = 8
"""Longest tuple key compiled; longer keys keep the Python path."""
SLOTS = 2 * TILE_CAPACITY
"""Hash slots: at most half full, since more than TILE_CAPACITY keys is an error."""
BLOCK_KEYS, BLOCK_ROWS, BLOCK_COUNT = 0, 1, 2
FULL = -2
KEY_SCRATCH = np.zeros(MAX_KEY_WIDTH, dtype=np.int64)
"""The key being numbered, copied out of its tuple (one per process, like SCRATCH_KEY)."""
"""What the callback answers when a new key would pass TILE_CAPACITY (no fault raised)."""


class TileTable:
    """One trainer's numbering of tile keys, and the block the compiled callback reads."""

    def __init__(self, width: int, block: np.ndarray) -> None:
        self.keys = np.zeros(SLOTS * width, dtype=np.int64)
        self.rows = np.full(SLOTS, EMPTY, dtype=np.int64)
        self.count = np.zeros(1, dtype=np.int64)
        self.block = block

    def activate(self) -> None:
        """Point the compiled callback at this table."""
        self.block[BLOCK_KEYS] = self.keys.ctypes.data
        self.block[BLOCK_ROWS] = self.rows.ctypes.data
        self.block[BLOCK_COUNT] = self.count.ctypes.data

    @property
    def full(self) -> bool:
        """Whether the table holds every tile a run may use."""
        return int(self.count[0]) >= TILE_CAPACITY


def key_type(jitted: Any, state_type: Any) -> tuple[int, Any]:
    """The width of the keys ``jitted(state)`` returns, and a function returning them as tuples.

    Raises TypeError unless it returns a list of integers or of tuples of integers.
    """
    jitted.compile((state_type,))
    returned = jitted.overloads[(state_type,)].signature.return_type
    item = getattr(returned, "dtype", None)
    if not isinstance(returned, nbt.List):
        raise TypeError(f"tiles returns {returned}, not a list")
    if isinstance(item, nbt.Integer):
        return 1, single_keys(jitted)
    if (
        isinstance(item, nbt.UniTuple)
        and isinstance(item.dtype, nbt.Integer)
        and 0 < item.count <= MAX_KEY_WIDTH
    ):
        return item.count, jitted
    raise TypeError(f"tile keys of type {item} (compiled: integers, or tuples of up to {MAX_KEY_WIDTH})")


def single_keys(jitted: Any) -> Any:
    """``jitted`` with each integer key made a one-item tuple."""

    @nb.njit(error_model="python")
    def as_tuples(state: Any) -> Any:
        return [(key,) for key in jitted(state)]

    return as_tuples


def tiles_wrapper(jitted: Any, decode: Any, width: int, block: np.ndarray) -> Any:
    """int64 tiles(int64 s): the state's sorted distinct rows into the scratch buffer; their
    count, -1 for a list the Python bridge would refuse, FULL past TILE_CAPACITY keys."""
    block_address, out_address = block.ctypes.data, SCRATCH_KEY.ctypes.data
    key_address = KEY_SCRATCH.ctypes.data

    @nb.cfunc(nbt.int64(nbt.int64), error_model="numpy")
    def wrapper(s: int) -> int:
        addresses = nb.carray(as_int64_pointer(block_address), 3)
        keys = nb.carray(as_int64_pointer(addresses[BLOCK_KEYS]), SLOTS * width)
        rows = nb.carray(as_int64_pointer(addresses[BLOCK_ROWS]), SLOTS)
        count = nb.carray(as_int64_pointer(addresses[BLOCK_COUNT]), 1)
        out = nb.carray(as_int64_pointer(out_address), MAX_TILES)
        buffer = nb.carray(as_int64_pointer(key_address), MAX_KEY_WIDTH)
        found = jitted(decode(s))
        if len(found) == 0 or len(found) > MAX_TILES:
            return -1
        n = 0
        for key in found:
            for j in range(width):  # one signature of row_of for every key type: it is cached
                buffer[j] = key[j]
            row = row_of(keys, rows, count, buffer, width)
            if row < 0:
                return FULL
            n = insert_sorted(out, n, row)
        return n

    return wrapper


@loop
def row_of(keys: Any, rows: Any, count: Any, key: Any, width: int) -> int:
    """The row of ``key``, numbered next if new; FULL if a new one would pass TILE_CAPACITY."""
    h = np.uint64(0x9E3779B97F4A7C15)
    for j in range(width):
        h = (h ^ np.uint64(key[j])) * np.uint64(0xBF58476D1CE4E5B9)
    mask = SLOTS - 1
    i = np.int64(h >> np.uint64(40)) & mask
    while rows[i] != EMPTY:
        same = True
        for j in range(width):
            if keys[i * width + j] != key[j]:
                same = False
                break
        if same:
            return rows[i]
        i = (i + 1) & mask
    if count[0] >= TILE_CAPACITY:
        return FULL
    for j in range(width):
        keys[i * width + j] = key[j]
    rows[i] = count[0]
    count[0] += 1
    return rows[i]


@loop
def insert_sorted(out: Any, n: int, row: int) -> int:
    """Put ``row`` into the sorted ``out[:n]`` unless it is there; the new count."""
    i = n
    while i > 0 and out[i - 1] > row:
        i -= 1
    if i > 0 and out[i - 1] == row:
        return n
    for j in range(n, i, -1):
        out[j] = out[j - 1]
    out[i] = row
    return n + 1

"""A compiled index from state keys to dense row numbers, for domains too big for a dense table.

Mario has about 3.65e10 states, so its weights cannot have a row per state. The index is an
open-addressing hash table (linear probing, ``tables.probe``) that gives each state key the
next row number the first time it is seen (0, 1, 2, ...), so the dense-row kernels work
with rows = visited states. A key's row never changes, not even when the table grows.

``row_keys`` is the way back, row to key, for the Python side: the participant's functions
are asked about states, not rows.

The table is at most half full: ``row_for_key`` refuses the insert that would pass that, so
a probe always meets an empty slot and ends. A loop checks ``index_full`` before each
iteration and returns to Python, which swaps in ``grown_index``, as with ``short_of_room``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from app.rl.agents.jit import hot
from app.rl.agents.slots import Slots
from app.rl.agents.tables import EMPTY, probe, rehash

INDEX_SLOTS = Slots(np.int64, ("used",))
"""The index's counters: rows assigned so far (also the next row number)."""
USED_ROWS = INDEX_SLOTS.index("used")


class StateIndex(NamedTuple):
    """An open-addressing table from state key to row number."""

    keys: np.ndarray  # int64 [capacity]: a state key >= 0, or EMPTY
    rows: np.ndarray  # int64 [capacity]: that key's row number, EMPTY with the key
    row_keys: np.ndarray  # int64 [capacity // 2]: the key of each row given so far
    counters: np.ndarray  # int64 INDEX_SLOTS


def new_state_index(capacity: int) -> StateIndex:
    """An empty index with ``capacity`` slots (a power of two, at least 2)."""
    if capacity < 2 or capacity & (capacity - 1):
        raise ValueError(f"capacity must be a power of two >= 2, not {capacity}")
    return StateIndex(
        keys=np.full(capacity, EMPTY, dtype=np.int64),
        rows=np.full(capacity, EMPTY, dtype=np.int64),
        row_keys=np.full(capacity // 2, EMPTY, dtype=np.int64),
        counters=INDEX_SLOTS.zeros(),
    )


@hot
def row_of_key(index, key):  # type: ignore[no-untyped-def]
    """The row of ``key``, or EMPTY if it has none (a negative key never has one)."""
    if key < 0:
        # No negative key is stored; -1 would "match" a free slot, so answer without probing.
        return EMPTY
    i = probe(index.keys, key)
    if index.keys[i] == key:
        return index.rows[i]
    return EMPTY


@hot
def row_for_key(index, key):  # type: ignore[no-untyped-def]
    """The row of ``key``, given the next row number if it is new (ValueError if key < 0)."""
    if key < 0:
        # -1 is EMPTY: stored, it would read as a free slot and get a new row per call.
        raise ValueError("state keys must be >= 0")
    i = probe(index.keys, key)
    if index.keys[i] == key:
        return index.rows[i]
    used = index.counters[USED_ROWS]
    if 2 * (used + 1) > index.keys.size:
        # Past half full the next probe could find no empty slot and never end.
        raise ValueError("state index full: grow it (index_full) before the iteration")
    index.keys[i] = key
    index.rows[i] = used
    index.row_keys[used] = key
    index.counters[USED_ROWS] = used + 1
    return used


@hot
def index_full(index, reserve):  # type: ignore[no-untyped-def]
    """Whether ``reserve`` more new keys would take the index past half full."""
    return 2 * (index.counters[USED_ROWS] + reserve) > index.keys.size


def rows_used(index: StateIndex) -> int:
    """Rows assigned so far: the dense tables need this many rows."""
    return int(index.counters[USED_ROWS])


def grown_index(index: StateIndex) -> StateIndex:
    """A copy with twice the capacity, every key keeping its row number."""
    bigger = new_state_index(index.keys.size * 2)
    rehash(index.keys, (index.rows,), bigger.keys, (bigger.rows,))
    bigger.row_keys[: index.row_keys.size] = index.row_keys
    bigger.counters[:] = index.counters
    return bigger


def key_of_row(index: StateIndex, row: int) -> int:
    """The state key that was given ``row`` (IndexError for a row not given yet)."""
    if not 0 <= row < rows_used(index):
        raise IndexError(f"row {row} has not been given to a state (rows used: {rows_used(index)})")
    return int(index.row_keys[row])

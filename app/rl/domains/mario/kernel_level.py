"""Compiled level generation: the levels of ``level.py``, draw for draw.

``generate_level(seed, cells, spawns, word)`` fills a preallocated ``cells`` (uint8
[256, 15]) and ``spawns`` (int16 [MAX_SPAWNS, 3], rows ``(kind, column, row)`` sorted by
column) and returns the spawn count; ``word`` (uint64 [1]) holds the splitmix64 state, so
nothing is allocated. The zone list of ``Level.zones`` is not kept: the game never reads it.
"""

from __future__ import annotations

import numpy as np

from app.rl.agents.jit import hot
from app.rl.domains.mario.level import (
    BRICK,
    BRICK_COIN,
    BRICK_POWER,
    COIN,
    EMPTY,
    FINAL_STRAIGHT,
    FLOWER,
    FLOWER_ODDS,
    GOLDEN_GAMMA,
    GOOMBA,
    GOOMBA_ODDS,
    GROUND,
    HILL_BODY,
    HILL_TOP,
    HILLS,
    LEVEL_HEIGHT,
    LEVEL_LENGTH,
    QUESTION_COIN,
    QUESTION_POWER,
    STRAIGHT,
    TOTAL_ZONE_ODDS,
    TUBE,
    TUBES,
    ZONE_ODDS,
)

MAX_SPAWNS = LEVEL_LENGTH
"""Room for every spawn: no two share a column (a zone's start, distinct hill edges, one
flower per tube column), so a level has at most one per column."""

# splitmix64's constants as uint64, so that every operation wraps at 64 bits as in level.py.
GAMMA = np.uint64(GOLDEN_GAMMA)
MIX_1 = np.uint64(0xBF58476D1CE4E5B9)
MIX_2 = np.uint64(0x94D049BB133111EB)
SHIFT_27 = np.uint64(27)
SHIFT_30 = np.uint64(30)
SHIFT_31 = np.uint64(31)
SHIFT_32 = np.uint64(32)

STRAIGHT_ODDS, HILL_ODDS = ZONE_ODDS[STRAIGHT], ZONE_ODDS[HILLS]


@hot
def next_word(word: np.ndarray) -> np.uint64:
    """The next 64-bit word of splitmix64 (as level.next_word)."""
    z = word[0] + GAMMA
    word[0] = z
    z = (z ^ (z >> SHIFT_30)) * MIX_1
    z = (z ^ (z >> SHIFT_27)) * MIX_2
    return z ^ (z >> SHIFT_31)


@hot
def below(word: np.ndarray, n: int) -> int:
    """A number in 0 .. n - 1: the top 32 bits scaled by n (as level.below)."""
    return int(((next_word(word) >> SHIFT_32) * np.uint64(n)) >> SHIFT_32)


@hot
def random_floor(word: np.ndarray) -> int:
    """The top ground row of a zone: 1 to 4 rows of ground."""
    return LEVEL_HEIGHT - 1 - below(word, 4)


@hot
def fill_ground(cells: np.ndarray, x0: int, x1: int, floor: int) -> None:
    """Ground from row ``floor`` down in columns x0 .. x1 - 1."""
    for x in range(x0, x1):
        for y in range(floor, LEVEL_HEIGHT):
            cells[x, y] = GROUND


@hot
def add_spawn(spawns: np.ndarray, n: int, kind: int, column: int, row: int) -> int:
    """Record a spawn; the new count."""
    spawns[n, 0] = kind
    spawns[n, 1] = column
    spawns[n, 2] = row
    return n + 1


@hot
def maybe_goomba(word: np.ndarray, spawns: np.ndarray, n: int, column: int, row: int) -> int:
    """A Goomba standing in (column, row) with odds 1 in GOOMBA_ODDS; the new count."""
    if below(word, GOOMBA_ODDS) == 0:
        return add_spawn(spawns, n, GOOMBA, column, row)
    return n


@hot
def span(word: np.ndarray, x0: int, x1: int) -> tuple[int, int]:
    """A run inside x0 + 1 .. x1 - 2, trimmed by 0-3 cells at each end."""
    start = x0 + 1 + below(word, 4)
    end = x1 - 1 - below(word, 4)
    return start, end


@hot
def block_kind(word: np.ndarray, inner: bool) -> int:
    """One block of a block line: ?-blocks (not at its ends), hiding bricks or plain bricks."""
    if inner and below(word, 3) == 0:
        return QUESTION_POWER if below(word, 4) == 0 else QUESTION_COIN
    if below(word, 4) == 0:
        return BRICK_POWER if below(word, 4) == 0 else BRICK_COIN
    return BRICK


@hot
def decorate(word: np.ndarray, cells: np.ndarray, x0: int, x1: int, floor: int) -> None:
    """A line of coins two rows above the floor and a line of blocks four rows above."""
    start, end = span(word, x0, x1)
    if end - start > 1:
        for x in range(start, end):
            cells[x, floor - 2] = COIN
    start, end = span(word, x0, x1)
    if end - start > 2:
        for x in range(start, end):
            cells[x, floor - 4] = block_kind(word, x != x0 + 1 and x != x1 - 2)


@hot
def build_straight(
    word: np.ndarray, cells: np.ndarray, x0: int, max_length: int, initial: bool
) -> tuple[int, int]:
    """Flat ground, decorated when longer than 5 (not the initial one); (length, floor)."""
    length = 10 + below(word, 5) if initial else 2 + below(word, 10)
    length = min(length, max_length)
    floor = random_floor(word)
    fill_ground(cells, x0, x0 + length, floor)
    if not initial and length > 5:
        decorate(word, cells, x0, x0 + length, floor)
    return length, floor


@hot
def bit_run(start: int, stop: int) -> int:
    """Bits start .. stop - 1 set: the hills' edge columns are kept as bits of one int."""
    return ((1 << (stop - start)) - 1) << start


@hot
def add_hill(
    word: np.ndarray,
    cells: np.ndarray,
    spawns: np.ndarray,
    n: int,
    x0: int,
    length: int,
    top: int,
    floor: int,
    occupied: int,
) -> tuple[bool, int, int]:
    """One hill with its top at row ``top``; (built, edge bits, spawn count).

    Nothing is built if its edges touch another hill's.
    """
    width = 3 + below(word, 5)
    left = 1 + below(word, length - width - 2)  # relative to x0
    if occupied & (bit_run(left - 1, left + 2) | bit_run(left + width - 1, left + width + 2)):
        return False, occupied, n
    occupied |= (1 << left) | (1 << (left + width))
    n = maybe_goomba(word, spawns, n, x0 + left, top - 1)
    for x in range(x0 + left, x0 + left + width):
        if cells[x, top] == EMPTY or cells[x, top] == HILL_BODY:
            cells[x, top] = HILL_TOP
        for y in range(top + 1, floor):
            if cells[x, y] == EMPTY:
                cells[x, y] = HILL_BODY
    return True, occupied, n


@hot
def build_hills(
    word: np.ndarray, cells: np.ndarray, spawns: np.ndarray, n: int, x0: int, max_length: int
) -> tuple[int, int, int]:
    """Flat ground with stacked hill platforms, each narrower one higher; (length, floor, count)."""
    length = min(10 + below(word, 10), max_length)
    floor = random_floor(word)
    fill_ground(cells, x0, x0 + length, floor)
    occupied = 0
    top = floor
    while True:
        top -= 2 + below(word, 3)
        if top <= 0:
            break
        built, occupied, n = add_hill(word, cells, spawns, n, x0, length, top, floor, occupied)
        if not built:
            break
    return length, floor, n


@hot
def build_tubes(
    word: np.ndarray, cells: np.ndarray, spawns: np.ndarray, n: int, x0: int, max_length: int
) -> tuple[int, int, int]:
    """Flat ground with 2-wide tubes 2-4 cells high, some holding a flower; (length, floor, count)."""
    length = min(5 + below(word, 10), max_length)
    floor = random_floor(word)
    fill_ground(cells, x0, x0 + length, floor)
    tube_x = x0 + 1 + below(word, 4)
    top = floor - 2 - below(word, 3)
    for x in range(x0, x0 + length):
        if x > tube_x + 1:
            tube_x += 3 + below(word, 4)
            top = floor - 2 - below(word, 3)
        if tube_x >= x0 + length - 2:
            tube_x += 10  # no tube may stick out of the zone
        if x == tube_x and below(word, FLOWER_ODDS) == 0:
            n = add_spawn(spawns, n, FLOWER, x, top)
        if tube_x <= x <= tube_x + 1:
            for y in range(top, floor):
                cells[x, y] = TUBE
    return length, floor, n


@hot
def zone_kind(draw: int) -> int:
    """The zone kind of a draw in 0 .. TOTAL_ZONE_ODDS - 1."""
    if draw < STRAIGHT_ODDS:
        return STRAIGHT
    if draw < STRAIGHT_ODDS + HILL_ODDS:
        return HILLS
    return TUBES


@hot
def build_zone(
    word: np.ndarray, cells: np.ndarray, spawns: np.ndarray, n: int, x0: int, max_length: int
) -> tuple[int, int]:
    """One zone drawn by the odds, with maybe a Goomba at its start column; (length, count)."""
    kind = zone_kind(below(word, TOTAL_ZONE_ODDS))
    if kind == STRAIGHT:
        length, floor = build_straight(word, cells, x0, max_length, False)
    elif kind == HILLS:
        length, floor, n = build_hills(word, cells, spawns, n, x0, max_length)
    else:
        length, floor, n = build_tubes(word, cells, spawns, n, x0, max_length)
    n = maybe_goomba(word, spawns, n, x0, floor - 1)
    return length, n


@hot
def sort_spawns(spawns: np.ndarray, n: int) -> None:
    """Stable insertion sort of the first n spawns by column, for activation in order."""
    for i in range(1, n):
        kind, column, row = spawns[i, 0], spawns[i, 1], spawns[i, 2]
        j = i
        while j > 0 and spawns[j - 1, 1] > column:
            for k in range(3):
                spawns[j, k] = spawns[j - 1, k]
            j -= 1
        spawns[j, 0], spawns[j, 1], spawns[j, 2] = kind, column, row


@hot
def clear_cells(cells: np.ndarray) -> None:
    """Every cell empty."""
    for x in range(LEVEL_LENGTH):
        for y in range(LEVEL_HEIGHT):
            cells[x, y] = EMPTY


@hot
def generate_level(seed: int, cells: np.ndarray, spawns: np.ndarray, word: np.ndarray) -> int:
    """The level of a seed into ``cells`` and ``spawns`` (as level.generate_level); the spawn count."""
    clear_cells(cells)
    word[0] = np.uint64(seed)  # the same 64 bits as seed & MASK64
    length, _ = build_straight(word, cells, 0, LEVEL_LENGTH, True)
    n = 0
    while length < LEVEL_LENGTH - FINAL_STRAIGHT:
        zone_length, n = build_zone(word, cells, spawns, n, length, LEVEL_LENGTH - length)
        length += zone_length
    fill_ground(cells, length, LEVEL_LENGTH, random_floor(word))
    sort_spawns(spawns, n)
    return n


@hot
def ground_top(cells: np.ndarray, column: int) -> int:
    """The top ground row of a column (the initial straight's floor in its columns)."""
    for y in range(LEVEL_HEIGHT):
        if cells[column, y] == GROUND:
            return y
    return LEVEL_HEIGHT

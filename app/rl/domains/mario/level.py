"""Difficulty-0 overground level generation from an integer level seed.

The level is a ``uint8`` array ``cells[x, y]`` of ``LEVEL_LENGTH`` columns by ``LEVEL_HEIGHT``
rows (row 0 at the top, as on screen) plus an ``int16`` array of enemy spawns, one row
``(kind, column, row)`` each. Every random number comes from the module's own splitmix64
generator in plain integer arithmetic, so that a compiled twin reproduces the same level from
the same seed draw for draw; numpy's and Python's generators are never used here.

Zones follow one another from the left: an initial straight, then zones drawn with odds
straight 20, hills 1, tubes 2 until at most ``FINAL_STRAIGHT`` columns are left, then
a final flat straight up to the exit at the last column. There are no gaps: every column has
ground.

Zone shapes follow the benchmark's generator: straights are 2-11 cells long (the initial one
10-14), on a floor 1-4 rows thick, and those longer than 5 carry a line of coins two rows above
the floor and a line of blocks four rows above it (?-blocks away from the line's ends with odds
1 in 3, a quarter of them hiding a power-up; then bricks hiding something with odds 1 in 4, a
quarter of those a power-up; plain bricks otherwise). Hill zones are 10-19 cells with stacked
hill platforms 3-7 wide, each 2-4 rows above the last, until one would touch another's edge.
Tube zones are 5-14 cells with 2-wide tubes 2-4 cells high, 3-6 columns apart.

Choices: MARIO.md gives no Goomba odds; one in ``GOOMBA_ODDS`` (4) at each zone's start column
(not the initial straight's) and on the first cell of each hill top is this engine's choice
(the original's difficulty-0 enemy lines give about one Goomba per 35 cells). Dead ends and
hidden (invisible) blocks of later benchmark versions are left out.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

LEVEL_LENGTH = 256
LEVEL_HEIGHT = 15
CELL = 16

# Cell kinds.
EMPTY = 0
GROUND = 1
HILL_TOP = 2  # a platform: solid from above only
HILL_BODY = 3  # scenery under a hill top: passable
BRICK = 4
BRICK_COIN = 5  # a brick hiding a coin
BRICK_POWER = 6  # a brick hiding a mushroom or a flower
QUESTION_COIN = 7
QUESTION_POWER = 8
USED_BLOCK = 9  # a bumped block: solid, empty
TUBE = 10
COIN = 11  # a free coin, picked up on touch
N_CELL_KINDS = 12

# Zone kinds, in the order of ZONE_ODDS.
STRAIGHT, HILLS, TUBES = 0, 1, 2
ZONE_ODDS = (20, 1, 2)
TOTAL_ZONE_ODDS = sum(ZONE_ODDS)
FINAL_STRAIGHT = 64  # zones are added while more than this many columns are left

# Enemy kinds.
GOOMBA, FLOWER = 0, 1
GOOMBA_ODDS = 4  # 1 in 4: a Goomba at a zone's start column, and on each hill top
FLOWER_ODDS = 11  # 1 in 11: a flower in a tube
EXIT_COLUMN = LEVEL_LENGTH - 1

MASK64 = (1 << 64) - 1
GOLDEN_GAMMA = 0x9E3779B97F4A7C15


class Level(NamedTuple):
    """A generated level: cells, enemy spawns ``(kind, column, row)`` sorted by column, the zones."""

    cells: np.ndarray
    spawns: np.ndarray
    zones: list[tuple[int, int, int]]  # (zone kind, start column, length), initial straight first
    start_floor: int


class Generator:
    """The level generator's state: the splitmix64 word, the cells and the spawns so far."""

    def __init__(self, seed: int) -> None:
        self.state = seed & MASK64
        self.cells = np.zeros((LEVEL_LENGTH, LEVEL_HEIGHT), dtype=np.uint8)
        self.spawns: list[tuple[int, int, int]] = []
        self.zones: list[tuple[int, int, int]] = []


def next_word(gen: Generator) -> int:
    """The next 64-bit word of splitmix64 (Steele, Lea and Flood 2014)."""
    gen.state = (gen.state + GOLDEN_GAMMA) & MASK64
    z = gen.state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
    return z ^ (z >> 31)


def below(gen: Generator, n: int) -> int:
    """A number in 0 .. n - 1: the top 32 bits scaled by n (no modulo, fits 64-bit arithmetic)."""
    return ((next_word(gen) >> 32) * n) >> 32


def random_floor(gen: Generator) -> int:
    """The top ground row of a zone: 1 to 4 rows of ground."""
    return LEVEL_HEIGHT - 1 - below(gen, 4)


def fill_ground(gen: Generator, x0: int, x1: int, floor: int) -> None:
    """Ground from row ``floor`` down in columns x0 .. x1 - 1."""
    gen.cells[x0:x1, floor:] = GROUND


def add_enemy(gen: Generator, kind: int, column: int, row: int) -> None:
    """Record a spawn."""
    gen.spawns.append((kind, column, row))


def maybe_goomba(gen: Generator, column: int, row: int) -> None:
    """A Goomba standing in (column, row) with odds 1 in GOOMBA_ODDS."""
    if below(gen, GOOMBA_ODDS) == 0:
        add_enemy(gen, GOOMBA, column, row)


def build_straight(gen: Generator, x0: int, max_length: int, initial: bool) -> tuple[int, int]:
    """Flat ground, decorated when longer than 5 (not the initial one); returns (length, floor)."""
    length = 10 + below(gen, 5) if initial else 2 + below(gen, 10)
    length = min(length, max_length)
    floor = random_floor(gen)
    fill_ground(gen, x0, x0 + length, floor)
    if not initial and length > 5:
        decorate(gen, x0, x0 + length, floor)
    return length, floor


def span(gen: Generator, x0: int, x1: int) -> tuple[int, int]:
    """A run inside x0 + 1 .. x1 - 2, trimmed by 0-3 cells at each end."""
    start = x0 + 1 + below(gen, 4)
    end = x1 - 1 - below(gen, 4)
    return start, end


def decorate(gen: Generator, x0: int, x1: int, floor: int) -> None:
    """A line of coins two rows above the floor and a line of blocks four rows above."""
    start, end = span(gen, x0, x1)
    if end - start > 1:
        gen.cells[start:end, floor - 2] = COIN
    start, end = span(gen, x0, x1)
    if end - start > 2:
        for x in range(start, end):
            gen.cells[x, floor - 4] = block_kind(gen, inner=x not in (x0 + 1, x1 - 2))


def block_kind(gen: Generator, inner: bool) -> int:
    """One block of a block line: ?-blocks (not at its ends), hiding bricks or plain bricks."""
    if inner and below(gen, 3) == 0:
        return QUESTION_POWER if below(gen, 4) == 0 else QUESTION_COIN
    if below(gen, 4) == 0:
        return BRICK_POWER if below(gen, 4) == 0 else BRICK_COIN
    return BRICK


def build_hills(gen: Generator, x0: int, max_length: int) -> tuple[int, int]:
    """Flat ground with stacked hill platforms, each narrower one higher; returns (length, floor)."""
    length = min(10 + below(gen, 10), max_length)
    floor = random_floor(gen)
    fill_ground(gen, x0, x0 + length, floor)
    occupied = np.zeros(length + 2, dtype=np.bool_)  # edge columns of the hills so far
    top = floor
    while True:
        top -= 2 + below(gen, 3)
        if top <= 0 or not add_hill(gen, x0, length, top, floor, occupied):
            break
    return length, floor


def add_hill(gen: Generator, x0: int, length: int, top: int, floor: int, occupied: np.ndarray) -> bool:
    """One hill with its top at row ``top``; False (nothing built) if its edges touch another's."""
    width = 3 + below(gen, 5)
    left = 1 + below(gen, length - width - 2)  # relative to x0
    if occupied[left - 1 : left + 2].any() or occupied[left + width - 1 : left + width + 2].any():
        return False
    occupied[left] = occupied[left + width] = True
    maybe_goomba(gen, x0 + left, top - 1)
    for x in range(x0 + left, x0 + left + width):
        column = gen.cells[x]
        if column[top] in (EMPTY, HILL_BODY):
            column[top] = HILL_TOP
        for y in range(top + 1, floor):
            if column[y] == EMPTY:
                column[y] = HILL_BODY
    return True


def build_tubes(gen: Generator, x0: int, max_length: int) -> tuple[int, int]:
    """Flat ground with 2-wide tubes 2-4 cells high, some holding a flower; returns (length, floor)."""
    length = min(5 + below(gen, 10), max_length)
    floor = random_floor(gen)
    fill_ground(gen, x0, x0 + length, floor)
    tube_x = x0 + 1 + below(gen, 4)
    top = floor - 2 - below(gen, 3)
    for x in range(x0, x0 + length):
        if x > tube_x + 1:
            tube_x += 3 + below(gen, 4)
            top = floor - 2 - below(gen, 3)
        if tube_x >= x0 + length - 2:
            tube_x += 10  # no tube may stick out of the zone
        if x == tube_x and below(gen, FLOWER_ODDS) == 0:
            add_enemy(gen, FLOWER, x, top)
        if tube_x <= x <= tube_x + 1:
            gen.cells[x, top:floor] = TUBE
    return length, floor


def build_zone(gen: Generator, x0: int, max_length: int) -> int:
    """One zone drawn by the odds, with maybe a Goomba at its start column; returns its length."""
    kind = zone_kind(below(gen, TOTAL_ZONE_ODDS))
    if kind == STRAIGHT:
        length, floor = build_straight(gen, x0, max_length, initial=False)
    elif kind == HILLS:
        length, floor = build_hills(gen, x0, max_length)
    else:
        length, floor = build_tubes(gen, x0, max_length)
    maybe_goomba(gen, x0, floor - 1)
    gen.zones.append((kind, x0, length))
    return length


def zone_kind(draw: int) -> int:
    """The zone kind of a draw in 0 .. TOTAL_ZONE_ODDS - 1."""
    for kind, odds in enumerate(ZONE_ODDS):
        if draw < odds:
            return kind
        draw -= odds
    raise ValueError(f"zone draw out of range: {draw}")


def generate_level(seed: int) -> Level:
    """The level of a seed: initial straight, zones, final straight, exit at the last column."""
    gen = Generator(seed)
    length, start_floor = build_straight(gen, 0, LEVEL_LENGTH, initial=True)
    gen.zones.append((STRAIGHT, 0, length))
    while length < LEVEL_LENGTH - FINAL_STRAIGHT:
        length += build_zone(gen, length, LEVEL_LENGTH - length)
    fill_ground(gen, length, LEVEL_LENGTH, random_floor(gen))
    gen.zones.append((STRAIGHT, length, LEVEL_LENGTH - length))
    spawns = np.array(gen.spawns, dtype=np.int16).reshape(-1, 3)
    spawns = spawns[np.argsort(spawns[:, 1], kind="stable")]  # by column, for activation in order
    return Level(gen.cells, spawns, gen.zones, start_floor)

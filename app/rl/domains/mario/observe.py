"""The agent's state: 27 variables packed in 10 integers, and their encoding as one key.

=====  ====================  =====  ==================================================
index  variable              range  how
=====  ====================  =====  ==================================================
0      can jump              0/1    on ground and JUMP not held on the last tick
1      on ground             0/1
2      able to shoot         0/1    RUN not held on the last tick (fire mode not checked)
3      direction             0-8    xdir + 3 ydir, each 0 fell, 1 same, 2 grew; 4 = still
4      close enemies         0-255  one bit per direction, 3 x 3 ring around Mario
5      mid-range enemies     0-255  the same, 7 x 7 box less the inner 3 x 3
6      far enemies           0      disabled in the study; the slot is kept
7      obstacles in front    0-15   bit i: the cell right of Mario, i rows up, is solid
8, 9   nearest enemy dx, dy  0-21   trunc(pixel delta / 13) + 10 if both in -10..10, else 21
=====  ====================  =====  ==================================================

Cells are (trunc(x / 16), trunc(y / 16)) of the feet. An enemy at row offset i and column
offset j sets bit ``(0 if i < 0 else 2 if i == 0 else 1) + 3 (0 if j < 0 else 2 if j == 0
else 1)``: bits 0..7 are up-left, down-left, left, up-right, down-right, right, up, down. Big
and fire Mario are two cells tall, so their window is centred one row higher (on the upper
cell); small Mario's is centred on his cell. An enemy in the centre cell sets no bit.
Obstacles count bricks, ?-blocks, used blocks and tubes, never ground or hills, on rows
Mario's feet row up to three above. The nearest enemy is the one at the least squared pixel
distance (the first in the game's list on a tie); deltas are enemy minus Mario.
"""

from __future__ import annotations

import math

import numpy as np

from app.rl.domains.mario.game import SMALL, MarioGame, cell_at, trunc_cell
from app.rl.domains.mario.level import (
    BRICK,
    BRICK_COIN,
    BRICK_POWER,
    QUESTION_COIN,
    QUESTION_POWER,
    TUBE,
    USED_BLOCK,
)

State = tuple[int, int, int, int, int, int, int, int, int, int]

RANGES = (2, 2, 2, 9, 256, 256, 1, 16, 22, 22)
N_STATES = math.prod(RANGES)
NAMES = (
    "can_jump",
    "on_ground",
    "able_to_shoot",
    "direction",
    "close_enemies",
    "mid_enemies",
    "far_enemies",
    "obstacles",
    "enemy_dx",
    "enemy_dy",
)
STILL = 4
NO_ENEMY = 21
DELTA_SCALE = 13
DELTA_REACH = 10
CLOSE_REACH = 1
MID_REACH = 3
OBSTACLE_ROWS = 4
OBSTACLE_KINDS = frozenset((BRICK, BRICK_COIN, BRICK_POWER, QUESTION_COIN, QUESTION_POWER, USED_BLOCK, TUBE))


def trend(now: float, before: float) -> int:
    """0 if the coordinate fell, 1 if unchanged, 2 if it grew."""
    return 0 if now < before else 1 if now == before else 2


def direction_bit(i: int, j: int) -> int:
    """The bit of an enemy at row offset i and column offset j (not both 0)."""
    row_part = 0 if i < 0 else 2 if i == 0 else 1
    column_part = 0 if j < 0 else 2 if j == 0 else 1
    return row_part + 3 * column_part


def window_centre(game: MarioGame) -> tuple[int, int]:
    """The cell the enemy windows are centred on: one row up for a two-cell-tall Mario."""
    mario = game.mario
    row = trunc_cell(mario.y) - (0 if mario.mode == SMALL else 1)
    return trunc_cell(mario.x), row


def enemy_bits(game: MarioGame) -> tuple[int, int]:
    """(close, mid-range) enemy bit sets."""
    cx, cy = window_centre(game)
    close = mid = 0
    for enemy in game.enemies:
        if not enemy.alive:
            continue
        j, i = trunc_cell(enemy.x) - cx, trunc_cell(enemy.y) - cy
        reach = max(abs(i), abs(j))
        if reach == 0 or reach > MID_REACH:
            continue
        if reach <= CLOSE_REACH:
            close |= 1 << direction_bit(i, j)
        else:
            mid |= 1 << direction_bit(i, j)
    return close, mid


def obstacles(game: MarioGame) -> int:
    """Bit i set if the cell right of Mario, i rows above his feet row, is a block or tube."""
    cx, cy = trunc_cell(game.mario.x) + 1, trunc_cell(game.mario.y)
    bits = 0
    for i in range(OBSTACLE_ROWS):
        if cell_at(game.cells, cx, cy - i) in OBSTACLE_KINDS:
            bits |= 1 << i
    return bits


def scaled_delta(delta: float) -> int:
    """trunc(delta / 13), toward zero."""
    return int(delta / DELTA_SCALE)


def nearest_enemy(game: MarioGame) -> tuple[int, int]:
    """(dx, dy) of the nearest live enemy, each trunc(delta / 13) + 10, or (21, 21)."""
    mario = game.mario
    best: tuple[float, float] | None = None
    best_distance = math.inf
    for enemy in game.enemies:
        dx, dy = enemy.x - mario.x, enemy.y - mario.y
        if enemy.alive and dx * dx + dy * dy < best_distance:
            best, best_distance = (dx, dy), dx * dx + dy * dy
    if best is None:
        return NO_ENEMY, NO_ENEMY
    sx, sy = scaled_delta(best[0]), scaled_delta(best[1])
    if abs(sx) > DELTA_REACH or abs(sy) > DELTA_REACH:
        return NO_ENEMY, NO_ENEMY
    return sx + DELTA_REACH, sy + DELTA_REACH


def observe(game: MarioGame) -> State:
    """The 10-integer state of the game now."""
    mario = game.mario
    direction = trend(mario.x, game.prev_x) + 3 * trend(mario.y, game.prev_y)
    close, mid = enemy_bits(game)
    dx, dy = nearest_enemy(game)
    return (
        int(mario.may_jump),
        int(mario.on_ground),
        int(mario.can_shoot),
        direction,
        close,
        mid,
        0,
        obstacles(game),
        dx,
        dy,
    )


def is_state(state: object) -> bool:
    """Whether ``state`` is a tuple of 10 ints, each in its range."""
    if not isinstance(state, tuple) or len(state) != len(RANGES):
        return False
    return all(
        isinstance(v, int | np.integer) and not isinstance(v, bool) and 0 <= v < size
        for v, size in zip(state, RANGES, strict=True)
    )


def encode(state: State) -> int:
    """The state's key in 0 .. N_STATES - 1 (mixed radix over the ranges, index 0 most significant)."""
    key = 0
    for value, size in zip(state, RANGES, strict=True):
        key = key * size + int(value)
    return key


def decode(key: int) -> State:
    """The state of a key."""
    values = []
    for size in reversed(RANGES):
        key, value = divmod(key, size)
        values.append(value)
    a, b, c, d, e, f, g, h, i, j = reversed(values)
    return (a, b, c, d, e, f, g, h, i, j)

"""The compiled Mario game's arrays: named slots, fixed-capacity tables, shared cell helpers.

A game lives in the arrays of a ``Game`` (``new_game()``): the level's cells and spawns,
Mario's slots (MARIO_SLOTS), the enemies and fireballs as rows of fixed-capacity tables
(ENEMY_SLOTS, FIREBALL_SLOTS) holding the plain game's lists in their order, with their
lengths in the game's counters (GAME_SLOTS). Bodies (Mario, an enemy, a fireball) share their
first slots (BODY_NAMES), so that one ``try_move`` moves any of them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from app.rl.agents.jit import hot
from app.rl.agents.slots import Slots
from app.rl.domains.mario.game import BIG_HEIGHT, MAX_FIREBALLS, SMALL, SMALL_HEIGHT, VIEW_WIDTH
from app.rl.domains.mario.kernel_level import MAX_SPAWNS
from app.rl.domains.mario.level import (
    BRICK,
    CELL,
    EMPTY,
    GROUND,
    LEVEL_HEIGHT,
    LEVEL_LENGTH,
    TUBE,
    USED_BLOCK,
)

BODY_NAMES = ("x", "y", "xa", "ya", "on_ground", "facing", "half_width", "height")
"""The slots every body has first, in this order: (x, y) is the middle of its feet."""
MARIO_SLOTS = Slots(
    np.float64,
    (
        *BODY_NAMES,
        "mode",
        "was_on_ground",
        "may_jump",
        "can_shoot",
        "jump_time",
        "invulnerable",
        "prev_x",
        "prev_y",
    ),
)
"""Mario: a body, his mode, key memory, jump time and invulnerability, and his position at
the start of the tick (flags are 0.0 or 1.0; counts are whole numbers)."""
ENEMY_SLOTS = Slots(np.float64, (*BODY_NAMES, "kind", "alive", "base_y", "phase", "timer"))
"""An enemy: a body, its kind, and a tube flower's hidden y, cycle phase and timer."""
FIREBALL_SLOTS = Slots(np.float64, (*BODY_NAMES, "alive"))
"""A fireball: a body that may have burnt out."""
GAME_SLOTS = Slots(
    np.int64, ("bonus", "ticks", "status", "timed_out", "n_spawns", "next_spawn", "n_enemies", "n_fireballs")
)
"""The game: bonus points, ticks played, status, time-out, the spawn table's length and the
next spawn to activate, and the lengths of the enemy and fireball lists."""

X = MARIO_SLOTS.index("x")
Y = MARIO_SLOTS.index("y")
XA = MARIO_SLOTS.index("xa")
YA = MARIO_SLOTS.index("ya")
ON_GROUND = MARIO_SLOTS.index("on_ground")
FACING = MARIO_SLOTS.index("facing")
HALF_WIDTH = MARIO_SLOTS.index("half_width")
HEIGHT = MARIO_SLOTS.index("height")
MODE = MARIO_SLOTS.index("mode")
WAS_ON_GROUND = MARIO_SLOTS.index("was_on_ground")
MAY_JUMP = MARIO_SLOTS.index("may_jump")
CAN_SHOOT = MARIO_SLOTS.index("can_shoot")
JUMP_TIME_LEFT = MARIO_SLOTS.index("jump_time")
INVULNERABLE = MARIO_SLOTS.index("invulnerable")
PREV_X = MARIO_SLOTS.index("prev_x")
PREV_Y = MARIO_SLOTS.index("prev_y")
KIND = ENEMY_SLOTS.index("kind")
ALIVE = ENEMY_SLOTS.index("alive")
BASE_Y = ENEMY_SLOTS.index("base_y")
PHASE = ENEMY_SLOTS.index("phase")
TIMER = ENEMY_SLOTS.index("timer")
FIREBALL_ALIVE = FIREBALL_SLOTS.index("alive")
BONUS = GAME_SLOTS.index("bonus")
TICKS = GAME_SLOTS.index("ticks")
STATUS = GAME_SLOTS.index("status")
TIMED_OUT = GAME_SLOTS.index("timed_out")
N_SPAWNS = GAME_SLOTS.index("n_spawns")
NEXT_SPAWN = GAME_SLOTS.index("next_spawn")
N_ENEMIES = GAME_SLOTS.index("n_enemies")
N_FIREBALLS = GAME_SLOTS.index("n_fireballs")

MAX_ENEMIES = MAX_SPAWNS  # every spawn becomes one enemy, once
FIREBALL_CAPACITY = MAX_FIREBALLS + 1
"""At most two fireballs fly at a tick's start; one may burn out and a third be thrown before
the dead one leaves the list at the tick's end."""
N_STATE = 10

# Flower phases.
HIDDEN, RISING, OUT, SINKING = 0, 1, 2, 3


class Game(NamedTuple):
    """One compiled game's arrays."""

    cells: np.ndarray  # uint8 [LEVEL_LENGTH, LEVEL_HEIGHT], indexed [x, y]
    spawns: np.ndarray  # int16 [MAX_SPAWNS, 3]: (kind, column, row) sorted by column
    word: np.ndarray  # uint64 [1]: the level generator's splitmix64 state
    mario: np.ndarray  # float64 MARIO_SLOTS
    enemies: np.ndarray  # float64 [MAX_ENEMIES, ENEMY_SLOTS.size]: the enemy list, in order
    fireballs: np.ndarray  # float64 [FIREBALL_CAPACITY, FIREBALL_SLOTS.size]
    game: np.ndarray  # int64 GAME_SLOTS
    state: np.ndarray  # int64 [10]: the last observed state


def new_game() -> Game:
    """The arrays of one game, empty until ``reset``."""
    return Game(
        cells=np.zeros((LEVEL_LENGTH, LEVEL_HEIGHT), dtype=np.uint8),
        spawns=np.zeros((MAX_SPAWNS, 3), dtype=np.int16),
        word=np.zeros(1, dtype=np.uint64),
        mario=MARIO_SLOTS.zeros(),
        enemies=np.zeros((MAX_ENEMIES, ENEMY_SLOTS.size), dtype=np.float64),
        fireballs=np.zeros((FIREBALL_CAPACITY, FIREBALL_SLOTS.size), dtype=np.float64),
        game=GAME_SLOTS.zeros(),
        state=np.zeros(N_STATE, dtype=np.int64),
    )


# --- shared helpers ---------------------------------------------------------------------


@hot
def set_mode(mario: np.ndarray, mode: int) -> None:
    """Change mode; big and fire Mario are 24 pixels tall."""
    mario[MODE] = mode
    mario[HEIGHT] = SMALL_HEIGHT if mode == SMALL else BIG_HEIGHT


@hot
def trunc_cell(pixel: float) -> int:
    """The cell index of a pixel coordinate, truncated toward zero as the original does."""
    return int(pixel / CELL)


@hot
def cell_at(cells: np.ndarray, cx: int, cy: int) -> int:
    """The cell kind at (cx, cy): empty above the level, edge cells repeated beyond the sides."""
    if cy < 0:
        return EMPTY
    return int(cells[min(max(cx, 0), LEVEL_LENGTH - 1), min(cy, LEVEL_HEIGHT - 1)])


@hot
def solid(kind: int) -> bool:
    """Ground, tubes and every block (bricks, ?-blocks, used blocks): game.SOLID_KINDS."""
    return kind == GROUND or kind == TUBE or BRICK <= kind <= USED_BLOCK


@hot
def camera_x(mario_x: float) -> float:
    """The left edge of the view, centred on Mario and kept inside the level."""
    return min(max(mario_x - VIEW_WIDTH / 2, 0.0), float(LEVEL_LENGTH * CELL - VIEW_WIDTH))

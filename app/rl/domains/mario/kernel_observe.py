"""The compiled agent's state: ``observe.observe`` and ``observe.encode`` on a ``Game``'s arrays."""

from __future__ import annotations

import numpy as np

from app.rl.agents.jit import hot
from app.rl.domains.mario.game import SMALL
from app.rl.domains.mario.kernel_state import (
    ALIVE,
    CAN_SHOOT,
    MAY_JUMP,
    MODE,
    N_ENEMIES,
    ON_GROUND,
    PREV_X,
    PREV_Y,
    Game,
    X,
    Y,
    cell_at,
    solid,
    trunc_cell,
)
from app.rl.domains.mario.level import GROUND
from app.rl.domains.mario.observe import (
    CLOSE_REACH,
    DELTA_REACH,
    DELTA_SCALE,
    MID_REACH,
    NO_ENEMY,
    OBSTACLE_ROWS,
    RANGES,
)

RADICES = np.array(RANGES, dtype=np.int64)
N_VARIABLES = len(RANGES)


@hot
def trend(now: float, before: float) -> int:
    """0 if the coordinate fell, 1 if unchanged, 2 if it grew."""
    return 0 if now < before else 1 if now == before else 2


@hot
def direction_bit(i: int, j: int) -> int:
    """The bit of an enemy at row offset i and column offset j (not both 0)."""
    row_part = 0 if i < 0 else 2 if i == 0 else 1
    column_part = 0 if j < 0 else 2 if j == 0 else 1
    return row_part + 3 * column_part


@hot
def enemy_bits(g: Game) -> tuple[int, int]:
    """(close, mid-range) enemy bit sets, around the upper cell of a two-cell-tall Mario."""
    m = g.mario
    cx = trunc_cell(m[X])
    cy = trunc_cell(m[Y]) - (0 if m[MODE] == SMALL else 1)
    close = mid = 0
    for k in range(g.game[N_ENEMIES]):
        enemy = g.enemies[k]
        if enemy[ALIVE] == 0.0:
            continue
        j, i = trunc_cell(enemy[X]) - cx, trunc_cell(enemy[Y]) - cy
        reach = max(abs(i), abs(j))
        if reach == 0 or reach > MID_REACH:
            continue
        if reach <= CLOSE_REACH:
            close |= 1 << direction_bit(i, j)
        else:
            mid |= 1 << direction_bit(i, j)
    return close, mid


@hot
def obstacle(kind: int) -> bool:
    """Bricks, ?-blocks, used blocks and tubes: the solid cells other than ground."""
    return solid(kind) and kind != GROUND


@hot
def obstacles(g: Game) -> int:
    """Bit i set if the cell right of Mario, i rows above his feet row, is a block or tube."""
    cx, cy = trunc_cell(g.mario[X]) + 1, trunc_cell(g.mario[Y])
    bits = 0
    for i in range(OBSTACLE_ROWS):
        if obstacle(cell_at(g.cells, cx, cy - i)):
            bits |= 1 << i
    return bits


@hot
def nearest_enemy(g: Game) -> tuple[int, int]:
    """(dx, dy) of the nearest live enemy (the first on a tie), each trunc(delta / 13) + 10, or 21."""
    m = g.mario
    found = False
    best_dx = best_dy = 0.0
    best_distance = np.inf
    for k in range(g.game[N_ENEMIES]):
        enemy = g.enemies[k]
        dx, dy = enemy[X] - m[X], enemy[Y] - m[Y]
        if enemy[ALIVE] != 0.0 and dx * dx + dy * dy < best_distance:
            found, best_dx, best_dy, best_distance = True, dx, dy, dx * dx + dy * dy
    if not found:
        return NO_ENEMY, NO_ENEMY
    sx, sy = int(best_dx / DELTA_SCALE), int(best_dy / DELTA_SCALE)
    if abs(sx) > DELTA_REACH or abs(sy) > DELTA_REACH:
        return NO_ENEMY, NO_ENEMY
    return sx + DELTA_REACH, sy + DELTA_REACH


@hot
def encode(state: np.ndarray) -> int:
    """The state's key (mixed radix over the ranges, index 0 most significant), as observe.encode."""
    key = 0
    for k in range(N_VARIABLES):
        key = key * RADICES[k] + state[k]
    return key


@hot
def observe(g: Game, state: np.ndarray) -> int:
    """Write the 10 state integers of the game now into ``state``; their key."""
    m = g.mario
    state[0] = int(m[MAY_JUMP])
    state[1] = int(m[ON_GROUND])
    state[2] = int(m[CAN_SHOOT])
    state[3] = trend(m[X], m[PREV_X]) + 3 * trend(m[Y], m[PREV_Y])
    state[4], state[5] = enemy_bits(g)
    state[6] = 0  # far enemies: disabled in the study
    state[7] = obstacles(g)
    state[8], state[9] = nearest_enemy(g)
    return encode(state)

"""Compiled Mario collisions: bodies moving against the cells, coins and bumped blocks.

The same probes as ``game.py``, in the same order and short-circuiting as there, since a probe
may collect a coin or bump a block (which may change Mario's mode and so his height).
"""

from __future__ import annotations

import numpy as np

from app.rl.agents.jit import hot, top
from app.rl.domains.mario.game import (
    BIG,
    COIN_BONUS,
    FIRE,
    FLOWER_BONUS,
    HIDDEN_BLOCK_BONUS,
    MAX_STEP,
    MUSHROOM_BONUS,
    SMALL,
)
from app.rl.domains.mario.kernel_state import (
    ALIVE,
    BONUS,
    HALF_WIDTH,
    HEIGHT,
    JUMP_TIME_LEFT,
    MODE,
    N_ENEMIES,
    ON_GROUND,
    XA,
    YA,
    Game,
    X,
    Y,
    cell_at,
    set_mode,
    solid,
    trunc_cell,
)
from app.rl.domains.mario.level import (
    BRICK,
    BRICK_COIN,
    BRICK_POWER,
    CELL,
    COIN,
    EMPTY,
    HILL_TOP,
    LEVEL_HEIGHT,
    LEVEL_LENGTH,
    QUESTION_COIN,
    QUESTION_POWER,
    USED_BLOCK,
)


@hot
def blocking(kind: int, ya: float) -> bool:
    """Whether a cell kind stops a body moving with y-speed ``ya`` (hill tops only from above)."""
    return solid(kind) or (kind == HILL_TOP and ya > 0)


@hot
def probe(g: Game, body: np.ndarray, is_mario: bool, px: float, py: float, ya: float) -> bool:
    """Whether the point blocks ``body``; Mario collects coins he touches and bumps blocks he hits."""
    cx, cy = trunc_cell(px), trunc_cell(py)
    if cx == trunc_cell(body[X]) and cy == trunc_cell(body[Y]):
        return False  # a body is never blocked by the cell it stands in (hill tops from below)
    kind = cell_at(g.cells, cx, cy)
    if is_mario and kind == COIN and 0 <= cx < LEVEL_LENGTH and cy < LEVEL_HEIGHT:
        g.cells[cx, cy] = EMPTY
        g.game[BONUS] += COIN_BONUS
    stops = blocking(kind, ya)
    if stops and ya < 0 and is_mario:
        bump(g, cx, cy)
    return stops


@hot
def collides(g: Game, body: np.ndarray, is_mario: bool, xa: float, ya: float) -> bool:
    """Whether the box moved by (xa, ya) overlaps a blocking cell at its probe points.

    The probes run in game.collides's order and short-circuit as there: they collect coins.
    """
    x, y, w, h = body[X] + xa, body[Y] + ya, body[HALF_WIDTH], body[HEIGHT]
    hit = False
    if ya > 0:  # feet corners, first without the hill-top rule, then one pixel lower with it
        hit = (
            probe(g, body, is_mario, x - w, y, 0.0)
            or probe(g, body, is_mario, x + w, y, 0.0)
            or probe(g, body, is_mario, x - w, y + 1, ya)
            or probe(g, body, is_mario, x + w, y + 1, ya)
        )
    if ya < 0:  # head: middle, then corners
        hit = probe(g, body, is_mario, x, y - h, ya) or probe(g, body, is_mario, x - w, y - h, ya)
        hit = hit or probe(g, body, is_mario, x + w, y - h, ya)
    if xa != 0:  # the leading side at head, waist and feet; all three are probed (coins)
        side = x + w if xa > 0 else x - w
        head = probe(g, body, is_mario, side, y - h, ya)
        waist = probe(g, body, is_mario, side, y - h / 2, ya)
        feet = probe(g, body, is_mario, side, y, ya)
        hit = hit or head or waist or feet
    return hit


@hot
def snap(g: Game, body: np.ndarray, is_mario: bool, xa: float, ya: float) -> None:
    """Put a blocked body against the cell it hit and stop it in that direction."""
    w, h = body[HALF_WIDTH], body[HEIGHT]
    if xa < 0:
        body[X], body[XA] = trunc_cell(body[X] - w) * CELL + w, 0.0
    if xa > 0:
        body[X], body[XA] = (trunc_cell(body[X] + w) + 1) * CELL - w - 1, 0.0
    if ya < 0:
        body[Y], body[YA] = trunc_cell(body[Y] - h) * CELL + h, 0.0
        if is_mario:
            g.mario[JUMP_TIME_LEFT] = 0.0
    if ya > 0:
        feet = body[Y] - 1 if is_mario else body[Y]
        body[Y] = (trunc_cell(feet) + 1) * CELL - 1
        body[ON_GROUND] = 1.0


@hot
def move_by(g: Game, body: np.ndarray, is_mario: bool, xa: float, ya: float) -> bool:
    """One move of at most a step; on a collision snap to the cell and say False."""
    if collides(g, body, is_mario, xa, ya):
        snap(g, body, is_mario, xa, ya)
        return False
    body[X] += xa
    body[Y] += ya
    return True


@hot
def next_piece(xa: float, ya: float) -> tuple[float, float, bool]:
    """The next piece of a move, as game.try_move's loops cut it; (dx, dy, whether it is the last).

    game.try_move takes 8-pixel steps right, then down, then left, then up, then the rest:
    asking in that order each time gives the same pieces, since a step never flips a sign.
    """
    if xa > MAX_STEP:
        return float(MAX_STEP), 0.0, False
    if ya > MAX_STEP:
        return 0.0, float(MAX_STEP), False
    if xa < -MAX_STEP:
        return float(-MAX_STEP), 0.0, False
    if ya < -MAX_STEP:
        return 0.0, float(-MAX_STEP), False
    return xa, ya, True


@top
def try_move(g: Game, body: np.ndarray, is_mario: bool, xa: float, ya: float) -> bool:
    """Move by (xa, ya) in steps of at most 8 pixels, as game.try_move; False on a collision.

    Compiled once and called, not inlined, with one site for its ten probes: inlined copies
    of them took numba minutes to compile.
    """
    while True:
        dx, dy, last = next_piece(xa, ya)
        if not move_by(g, body, is_mario, dx, dy):
            return False
        if last:
            return True
        xa -= dx
        ya -= dy


# --- blocks and power-ups --------------------------------------------------------------


@top
def bump(g: Game, cx: int, cy: int) -> None:
    """Mario's head hits cell (cx, cy): blocks give what they hide, big Mario breaks bricks.

    Called, not inlined into the ten probes: it runs rarely and would multiply their code.
    """
    kind = cell_at(g.cells, cx, cy)
    hidden = kind == BRICK_COIN or kind == BRICK_POWER
    if hidden:
        g.game[BONUS] += HIDDEN_BLOCK_BONUS
    if kind == QUESTION_COIN or kind == BRICK_COIN:
        g.game[BONUS] += COIN_BONUS
    if kind == QUESTION_POWER or kind == BRICK_POWER:
        grant_power_up(g)
    if hidden or kind == QUESTION_COIN or kind == QUESTION_POWER:
        g.cells[cx, cy] = USED_BLOCK
    elif kind == BRICK and g.mario[MODE] != SMALL:
        g.cells[cx, cy] = EMPTY
    elif kind != BRICK:
        return
    bump_above(g, cx, cy)


@hot
def grant_power_up(g: Game) -> None:
    """A block's power-up, collected at once: a mushroom for small Mario, else a fire flower."""
    if g.mario[MODE] == SMALL:
        set_mode(g.mario, BIG)
        g.game[BONUS] += MUSHROOM_BONUS
    else:
        set_mode(g.mario, FIRE)
        g.game[BONUS] += FLOWER_BONUS


@hot
def bump_above(g: Game, cx: int, cy: int) -> None:
    """A bumped block collects a coin on it and knocks out enemies standing on it (no bonus)."""
    if cy > 0 and g.cells[cx, cy - 1] == COIN:
        g.cells[cx, cy - 1] = EMPTY
        g.game[BONUS] += COIN_BONUS
    left = cx * CELL
    for i in range(g.game[N_ENEMIES]):
        enemy = g.enemies[i]
        w = enemy[HALF_WIDTH]
        on_block = enemy[X] + w > left and enemy[X] - w < left + CELL
        if enemy[ALIVE] != 0.0 and on_block and trunc_cell(enemy[Y] - 1) == cy - 1:
            enemy[ALIVE] = 0.0

"""Compiled Mario: the game of ``game.py``, bit for bit.

``reset(g, level_seed, mode)`` starts an episode in a ``Game``'s arrays (kernel_state),
``tick(g, action)`` plays one tick and returns the reward; ``kernel_observe.observe`` reads the
state. Every float64 operation is the plain game's, in the same order, so positions, rewards
and states are identical, not just close. Enemies and fireballs keep the order of the plain
game's lists, so contacts are checked in the same order too.
"""

from __future__ import annotations

import numpy as np

from app.rl.agents.jit import hot, top
from app.rl.domains.mario.game import (
    DEAD,
    DEATH_PENALTY,
    ENEMY_GRAVITY,
    ENEMY_HALF_WIDTH,
    ENEMY_HEIGHT,
    FIRE,
    FIREBALL_BOUNCE,
    FIREBALL_DAMPING,
    FIREBALL_GRAVITY,
    FIREBALL_HALF_WIDTH,
    FIREBALL_HEIGHT,
    FIREBALL_SPEED,
    FLOWER_RISE,
    FLOWER_SHOW,
    FLOWER_SHY,
    FLOWER_WAIT,
    GOOMBA_SPEED,
    GRAVITY,
    HURT_PENALTY,
    INVULNERABLE_TICKS,
    JUMP_SPEED,
    JUMP_TIME,
    MARIO_HALF_WIDTH,
    MAX_FIREBALLS,
    MAX_TICKS,
    RESTING_SPEED,
    RUN_ACCELERATION,
    RUNNING,
    SMALL,
    SNAP_SPEED,
    START_X,
    STOMP_BONUS,
    STOMP_JUMP_TIME,
    VIEW_MARGIN,
    VIEW_WIDTH,
    WALK_ACCELERATION,
    WIN_BONUS,
    WON,
    X_DAMPING,
    Y_DAMPING,
)
from app.rl.domains.mario.kernel_collide import try_move
from app.rl.domains.mario.kernel_level import generate_level, ground_top
from app.rl.domains.mario.kernel_state import (
    ALIVE,
    BASE_Y,
    BONUS,
    CAN_SHOOT,
    FACING,
    FIREBALL_ALIVE,
    HALF_WIDTH,
    HEIGHT,
    INVULNERABLE,
    JUMP_TIME_LEFT,
    KIND,
    MAY_JUMP,
    MODE,
    N_ENEMIES,
    N_FIREBALLS,
    N_SPAWNS,
    NEXT_SPAWN,
    ON_GROUND,
    PHASE,
    PREV_X,
    PREV_Y,
    STATUS,
    TICKS,
    TIMED_OUT,
    TIMER,
    WAS_ON_GROUND,
    XA,
    YA,
    Game,
    X,
    Y,
    camera_x,
    set_mode,
)
from app.rl.domains.mario.level import CELL, EXIT_COLUMN, FLOWER, LEVEL_HEIGHT, LEVEL_LENGTH

# Flower phases.
HIDDEN, RISING, OUT, SINKING = 0, 1, 2, 3

# --- starting an episode ---------------------------------------------------------------


@top
def reset(g: Game, level_seed: int, mode: int) -> None:
    """The level of ``level_seed`` and Mario standing at its start in ``mode`` (as MarioGame).

    Called, not inlined, as ``tick`` is: the drivers then share one compiled copy.
    """
    s, m = g.game, g.mario
    for k in range(s.shape[0]):
        s[k] = 0
    s[N_SPAWNS] = generate_level(level_seed, g.cells, g.spawns, g.word)
    s[STATUS] = RUNNING
    for k in range(m.shape[0]):
        m[k] = 0.0
    m[X] = START_X
    m[Y] = ground_top(g.cells, 0) * CELL - 1.0
    m[FACING] = 1.0
    m[HALF_WIDTH] = MARIO_HALF_WIDTH
    set_mode(m, mode)
    # place_mario: at rest on the ground, with the small downward speed of a landed body.
    m[YA] = RESTING_SPEED
    m[ON_GROUND] = m[WAS_ON_GROUND] = 1.0
    m[PREV_X], m[PREV_Y] = m[X], m[Y]


# --- Mario -----------------------------------------------------------------------------


@hot
def move_mario(g: Game, action: int) -> None:
    """Mario's tick: keys, jump, fire, then the move and the speed updates."""
    m = g.mario
    horizontal, jump, run = action % 3, action // 3 % 2 == 1, action >= 6
    if m[INVULNERABLE] > 0:
        m[INVULNERABLE] -= 1.0
    m[WAS_ON_GROUND] = m[ON_GROUND]
    if m[XA] > 2:
        m[FACING] = 1.0
    if m[XA] < -2:
        m[FACING] = -1.0
    apply_jump(m, jump)
    apply_walk(m, horizontal, RUN_ACCELERATION if run else WALK_ACCELERATION)
    if run and m[CAN_SHOOT] != 0.0 and m[MODE] == FIRE and live_fireballs(g) < MAX_FIREBALLS:
        throw_fireball(g)
    m[CAN_SHOOT] = 0.0 if run else 1.0
    m[MAY_JUMP] = 1.0 if m[ON_GROUND] != 0.0 and not jump else 0.0
    if abs(m[XA]) < SNAP_SPEED:
        m[XA] = 0.0
    m[ON_GROUND] = 0.0
    try_move(g, m, True, m[XA], 0.0)
    try_move(g, m, True, 0.0, m[YA])
    keep_in_level(g)
    update_speeds(m)


@hot
def apply_jump(m: np.ndarray, jump: bool) -> None:
    """A new jump from the ground, the boost while JUMP is held, or its end on release."""
    if not jump:
        m[JUMP_TIME_LEFT] = 0.0
    elif m[ON_GROUND] != 0.0 and m[MAY_JUMP] != 0.0:
        m[JUMP_TIME_LEFT] = JUMP_TIME
        m[YA] = JUMP_TIME * JUMP_SPEED
        m[ON_GROUND] = 0.0
    elif m[JUMP_TIME_LEFT] > 0:
        m[YA] = m[JUMP_TIME_LEFT] * JUMP_SPEED
        m[JUMP_TIME_LEFT] -= 1.0


@hot
def apply_walk(m: np.ndarray, horizontal: int, acceleration: float) -> None:
    """LEFT or RIGHT accelerates and turns Mario."""
    if horizontal == 1:
        m[XA] -= acceleration
        m[FACING] = -1.0
    elif horizontal == 2:
        m[XA] += acceleration
        m[FACING] = 1.0


@hot
def keep_in_level(g: Game) -> None:
    """Walls at both ends; passing the exit column wins."""
    m = g.mario
    if m[X] < 0:
        m[X], m[XA] = 0.0, 0.0
    if m[X] > EXIT_COLUMN * CELL:
        end(g, WON, WIN_BONUS)
    if m[X] > LEVEL_LENGTH * CELL:
        m[X], m[XA] = float(LEVEL_LENGTH * CELL), 0.0


@hot
def update_speeds(m: np.ndarray) -> None:
    """Damping after the move, and gravity while airborne."""
    m[YA] *= Y_DAMPING
    m[XA] *= X_DAMPING
    if m[ON_GROUND] == 0.0:
        m[YA] += GRAVITY


@hot
def live_fireballs(g: Game) -> int:
    """Fireballs still flying."""
    n = 0
    for k in range(g.game[N_FIREBALLS]):
        if g.fireballs[k, FIREBALL_ALIVE] != 0.0:
            n += 1
    return n


@hot
def throw_fireball(g: Game) -> None:
    """A fireball from Mario's hand, added to the list and moving at once."""
    m = g.mario
    fireball = g.fireballs[g.game[N_FIREBALLS]]
    g.game[N_FIREBALLS] += 1
    fireball[X], fireball[Y] = m[X] + m[FACING] * 6, m[Y] - 20
    fireball[FACING] = m[FACING]
    fireball[XA], fireball[YA] = m[FACING] * FIREBALL_SPEED, 4.0
    fireball[ON_GROUND] = 0.0
    fireball[HALF_WIDTH], fireball[HEIGHT] = FIREBALL_HALF_WIDTH, FIREBALL_HEIGHT
    fireball[FIREBALL_ALIVE] = 1.0
    move_fireball(g, fireball)


@hot
def hurt(g: Game) -> None:
    """An enemy touches Mario: down one mode with 32 ticks of invulnerability, or death if small."""
    m = g.mario
    if m[INVULNERABLE] > 0 or g.game[STATUS] != RUNNING:
        return
    if m[MODE] == SMALL:
        end(g, DEAD, DEATH_PENALTY)
        return
    set_mode(m, int(m[MODE]) - 1)
    m[INVULNERABLE] = INVULNERABLE_TICKS
    g.game[BONUS] += HURT_PENALTY


@hot
def stomp(g: Game, enemy: np.ndarray) -> None:
    """Mario lands on an enemy: it dies (+10) and he bounces as from a jump of time 8."""
    m = g.mario
    enemy[ALIVE] = 0.0
    g.game[BONUS] += STOMP_BONUS
    try_move(g, m, True, 0.0, enemy[Y] - enemy[HEIGHT] / 2 - m[Y])
    m[JUMP_TIME_LEFT] = STOMP_JUMP_TIME
    m[YA] = STOMP_JUMP_TIME * JUMP_SPEED
    m[ON_GROUND] = 0.0
    m[INVULNERABLE] = 1.0  # no hurt from another enemy in the same tick


@hot
def end(g: Game, status: int, bonus: int) -> None:
    """A win or a death (time-out included) ends a running game with its bonus."""
    if g.game[STATUS] == RUNNING:
        g.game[STATUS] = status
        g.game[BONUS] += bonus


# --- enemies and fireballs -------------------------------------------------------------


@hot
def activate_spawns(g: Game) -> None:
    """Enemies come to life, once each and in column order, as the view's right edge (plus a
    cell) reaches them."""
    s = g.game
    last = int(camera_x(g.mario[X]) + VIEW_WIDTH) // CELL + 1
    while s[NEXT_SPAWN] < s[N_SPAWNS] and g.spawns[s[NEXT_SPAWN], 1] <= last:
        spawn = g.spawns[s[NEXT_SPAWN]]
        add_enemy(g, g.enemies[s[N_ENEMIES]], spawn[0], spawn[1], spawn[2])
        s[N_ENEMIES] += 1
        s[NEXT_SPAWN] += 1


@hot
def add_enemy(g: Game, enemy: np.ndarray, kind: int, column: int, row: int) -> None:
    """A Goomba walks toward Mario from its cell's floor; a flower hides in its tube."""
    for k in range(enemy.shape[0]):
        enemy[k] = 0.0
    enemy[KIND], enemy[ALIVE] = kind, 1.0
    enemy[HALF_WIDTH], enemy[HEIGHT] = ENEMY_HALF_WIDTH, ENEMY_HEIGHT
    if kind == FLOWER:
        enemy[X], enemy[Y], enemy[FACING] = column * CELL + CELL, row * CELL + FLOWER_RISE, 1.0
    else:
        middle = column * CELL + CELL / 2
        enemy[X], enemy[Y] = middle, row * CELL + CELL - 1
        enemy[FACING] = -1.0 if middle > g.mario[X] + 16 else 1.0
    enemy[BASE_Y] = enemy[Y]


@hot
def move_others(g: Game) -> None:
    """Every live enemy and fireball moves."""
    for i in range(g.game[N_ENEMIES]):
        enemy = g.enemies[i]
        if enemy[ALIVE] == 0.0:
            continue
        if enemy[KIND] == FLOWER:
            move_flower(g, enemy)
        else:
            move_goomba(g, enemy)
    for k in range(g.game[N_FIREBALLS]):
        if g.fireballs[k, FIREBALL_ALIVE] != 0.0:
            move_fireball(g, g.fireballs[k])


@hot
def move_goomba(g: Game, goomba: np.ndarray) -> None:
    """Walk at 1.75 px a tick, turn at walls, fall with gravity 2."""
    goomba[XA] = goomba[FACING] * GOOMBA_SPEED
    if not try_move(g, goomba, False, goomba[XA], 0.0):
        goomba[FACING] = -goomba[FACING]
    goomba[ON_GROUND] = 0.0
    try_move(g, goomba, False, 0.0, goomba[YA])
    goomba[YA] *= Y_DAMPING
    goomba[XA] *= X_DAMPING
    if goomba[ON_GROUND] == 0.0:
        goomba[YA] += ENEMY_GRAVITY


@hot
def move_flower(g: Game, flower: np.ndarray) -> None:
    """Hide, rise 1 px a tick, stay out, sink; it will not rise while Mario is close."""
    flower[TIMER] += 1.0
    phase = flower[PHASE]
    if phase == HIDDEN:
        if flower[TIMER] >= FLOWER_WAIT and abs(g.mario[X] - flower[X]) > FLOWER_SHY:
            flower[PHASE], flower[TIMER] = RISING, 0.0
    elif phase == RISING:
        flower[Y] -= 1.0
        if flower[Y] <= flower[BASE_Y] - FLOWER_RISE:
            flower[PHASE], flower[TIMER] = OUT, 0.0
    elif phase == OUT:
        if flower[TIMER] >= FLOWER_SHOW:
            flower[PHASE], flower[TIMER] = SINKING, 0.0
    else:
        flower[Y] += 1.0
        if flower[Y] >= flower[BASE_Y]:
            flower[PHASE], flower[TIMER] = HIDDEN, 0.0


@hot
def move_fireball(g: Game, fireball: np.ndarray) -> None:
    """Fly at 8 px a tick, bounce on the ground, burn out on a wall."""
    fireball[XA] = fireball[FACING] * FIREBALL_SPEED
    if not try_move(g, fireball, False, fireball[XA], 0.0):
        fireball[FIREBALL_ALIVE] = 0.0
        return
    fireball[ON_GROUND] = 0.0
    try_move(g, fireball, False, 0.0, fireball[YA])
    if fireball[ON_GROUND] != 0.0:
        fireball[YA] = FIREBALL_BOUNCE
    fireball[YA] *= FIREBALL_DAMPING
    if fireball[ON_GROUND] == 0.0:
        fireball[YA] += FIREBALL_GRAVITY


@hot
def check_contacts(g: Game) -> None:
    """Enemies against Mario, then fireballs against enemies (a fireball kill scores nothing)."""
    for i in range(g.game[N_ENEMIES]):
        if g.enemies[i, ALIVE] != 0.0 and g.game[STATUS] == RUNNING:
            touch_mario(g, g.enemies[i])
    for k in range(g.game[N_FIREBALLS]):
        fireball = g.fireballs[k]
        for i in range(g.game[N_ENEMIES]):
            enemy = g.enemies[i]
            if fireball[FIREBALL_ALIVE] != 0.0 and enemy[ALIVE] != 0.0 and fireball_hits(fireball, enemy):
                enemy[ALIVE] = 0.0
                fireball[FIREBALL_ALIVE] = 0.0


@hot
def touch_mario(g: Game, enemy: np.ndarray) -> None:
    """Overlap with Mario: a stomp if he falls onto it from above its feet, else he is hurt."""
    m = g.mario
    xd, yd = m[X] - enemy[X], m[Y] - enemy[Y]
    reach = enemy[HALF_WIDTH] * 2 + 4
    if not (-reach < xd < reach and -enemy[HEIGHT] < yd < m[HEIGHT]):
        return
    standing = m[ON_GROUND] != 0.0 and m[WAS_ON_GROUND] != 0.0
    if m[YA] > 0 and yd <= 0 and not standing:
        stomp(g, enemy)
    else:
        hurt(g)


@hot
def fireball_hits(fireball: np.ndarray, enemy: np.ndarray) -> bool:
    """Whether a fireball overlaps an enemy."""
    xd, yd = fireball[X] - enemy[X], fireball[Y] - enemy[Y]
    return -CELL < xd < CELL and -enemy[HEIGHT] < yd < fireball[HEIGHT]


@hot
def out_of_view(body: np.ndarray, cam: float) -> bool:
    """More than 64 px left or right of the view, or below the level."""
    xd = body[X] - cam
    return xd < -VIEW_MARGIN or xd > VIEW_WIDTH + VIEW_MARGIN or body[Y] > LEVEL_HEIGHT * CELL + VIEW_MARGIN


@hot
def keep_alive(table: np.ndarray, n: int, alive: int) -> int:
    """Drop the dead rows of the first n, keeping the others' order; the new count."""
    kept = 0
    for i in range(n):
        if table[i, alive] == 0.0:
            continue
        if kept != i:
            for k in range(table.shape[1]):
                table[kept, k] = table[i, k]
        kept += 1
    return kept


@hot
def remove_out_of_view(g: Game) -> None:
    """Enemies and fireballs more than 64 px outside the view are removed and never come back."""
    s = g.game
    cam = camera_x(g.mario[X])
    for i in range(s[N_ENEMIES]):
        if out_of_view(g.enemies[i], cam):
            g.enemies[i, ALIVE] = 0.0
    for k in range(s[N_FIREBALLS]):
        if out_of_view(g.fireballs[k], cam):
            g.fireballs[k, FIREBALL_ALIVE] = 0.0
    s[N_ENEMIES] = keep_alive(g.enemies, s[N_ENEMIES], ALIVE)
    s[N_FIREBALLS] = keep_alive(g.fireballs, s[N_FIREBALLS], FIREBALL_ALIVE)


# --- a tick ----------------------------------------------------------------------------


@top
def tick(g: Game, action: int) -> int:
    """Play one tick with ``action`` (0 .. 11), in MarioGame.tick's order; the change in bonus.

    Called, not inlined: each driver inlining it took numba another minute to compile, and
    one call a tick costs nothing beside the tick's work.
    """
    s, m = g.game, g.mario
    if s[STATUS] != RUNNING:
        return 0
    before = s[BONUS]
    s[TICKS] += 1
    m[PREV_X], m[PREV_Y] = m[X], m[Y]
    if s[TICKS] >= MAX_TICKS:
        s[TIMED_OUT] = 1
        end(g, DEAD, DEATH_PENALTY)
        return s[BONUS] - before
    activate_spawns(g)
    move_others(g)
    move_mario(g, action)
    check_contacts(g)
    remove_out_of_view(g)
    return s[BONUS] - before

"""The Mario game state and one tick of its physics, in plain Python.

Units are pixels and ticks; y grows downward and a body's (x, y) is the middle of its feet.
A ``MarioGame`` holds plain attributes so that tests can build a scene by hand: make one with
``MarioGame.flat()`` (or from a generated ``Level``), then set ``game.cells[x, y]``, call
``game.place_mario(...)`` and ``game.add_enemy(...)``, and step it with ``game.tick(action)``.

Order of a tick: the clock (the 3,000th tick is a time-out death and nothing moves), enemies
whose column comes into the 320-pixel camera view are activated, enemies and fireballs move,
Mario moves (and may throw a fireball, which moves at once), each enemy checks contact with
Mario (stomp or hurt), each fireball checks contact with the enemies, and bodies more than 64
pixels out of view are removed for good (no respawn). The game draws no random numbers.

Choices and simplifications (the benchmark's facts otherwise, from its public Java source):

- Power-ups are collected when their block is bumped, with no moving sprite: a mushroom
  (+58, small -> big) for small Mario, else a fire flower (+64, -> fire; +64 again for fire
  Mario, as the original counts every flower). A brick hiding a coin or a power-up is a hidden
  block: +24, plus its coin (+16) or power-up. A ?-block's coin is +16. A bumped block is used
  up; it also collects a coin on top of it and knocks out enemies standing on it (no bonus).
  Big and fire Mario break plain bricks.
- A stomp is the original's rule: Mario falling (y-speed > 0, not standing since the last
  tick) with his feet no lower than the enemy's (MARIO.md's "top half" of a 12-pixel enemy).
  The stomped enemy vanishes at once (the original leaves a flat sprite for 10 ticks that no
  longer touches anything). The killing hit on small Mario scores -512 only, not also -42.
- Small Mario's box is 12 pixels tall (one cell, as in the original), big and fire Mario's 24.
- Sliding, wall jumps, ducking, shells and carrying are left out. Mario starts standing on
  the initial straight at x = 32 (the original drops him from the top of the screen).
- Tube flowers follow a fixed cycle: hidden 40 ticks (longer while Mario is within 24 px),
  rise 24 px at 1 px a tick, stay 30 ticks, sink back. Fireballs fly at 8 px a tick, bounce
  off the ground at y-speed -10 (x 0.95 damping, gravity 1.5) and burn out on walls.
- Enemies activate once, in column order, as the view reaches their spawn column, and are
  gone for good once more than 64 px out of view (the original may respawn them).
"""

from __future__ import annotations

import numpy as np

from app.rl.domains.mario.level import (
    BRICK,
    BRICK_COIN,
    BRICK_POWER,
    CELL,
    COIN,
    EMPTY,
    EXIT_COLUMN,
    FLOWER,
    GOOMBA,
    GROUND,
    HILL_TOP,
    LEVEL_HEIGHT,
    LEVEL_LENGTH,
    QUESTION_COIN,
    QUESTION_POWER,
    TUBE,
    USED_BLOCK,
    Level,
)

N_ACTIONS = 12
MAX_TICKS = 3000  # 200 game-seconds x 15 ticks

# Mario's modes.
SMALL, BIG, FIRE = 0, 1, 2
MODE_NAMES = ("small", "big", "fire")

# Game status.
RUNNING, WON, DEAD = 0, 1, 2

# Mario's physics.
WALK_ACCELERATION = 0.6
RUN_ACCELERATION = 1.2
X_DAMPING = 0.89
SNAP_SPEED = 0.5  # below this x-speed Mario stops
Y_DAMPING = 0.85
GRAVITY = 3.0
JUMP_TIME = 7
JUMP_SPEED = -1.9  # y-speed per tick of jump time
STOMP_JUMP_TIME = 8
MARIO_HALF_WIDTH = 4
SMALL_HEIGHT = 12
BIG_HEIGHT = 24
INVULNERABLE_TICKS = 32
RESTING_SPEED = 1.0
START_X = 32.0
MAX_STEP = 8  # larger moves are cut into 8-pixel steps so nothing tunnels through a cell

# Enemies and fireballs.
GOOMBA_SPEED = 1.75
ENEMY_GRAVITY = 2.0
ENEMY_HALF_WIDTH = 4
ENEMY_HEIGHT = 12
FLOWER_RISE = 24  # pixels between hidden in the tube and fully out
FLOWER_WAIT = 40  # ticks hidden before rising again
FLOWER_SHOW = 30  # ticks fully out
FLOWER_SHY = 24  # the flower stays hidden while Mario is this close horizontally
FIREBALL_SPEED = 8.0
FIREBALL_HALF_WIDTH = 4
FIREBALL_HEIGHT = 8
FIREBALL_BOUNCE = -10.0
FIREBALL_GRAVITY = 1.5
FIREBALL_DAMPING = 0.95
MAX_FIREBALLS = 2

# The camera: 320 x 240 pixels, Mario kept in the middle.
VIEW_WIDTH = 320
VIEW_MARGIN = 64

# Bonus points (the reward is their change).
STOMP_BONUS = 10
COIN_BONUS = 16
MUSHROOM_BONUS = 58
FLOWER_BONUS = 64
HIDDEN_BLOCK_BONUS = 24
HURT_PENALTY = -42
WIN_BONUS = 1024
DEATH_PENALTY = -512

# Spawn states.
DORMANT, ACTIVE, GONE = 0, 1, 2

BLOCK_KINDS = (BRICK, BRICK_COIN, BRICK_POWER, QUESTION_COIN, QUESTION_POWER, USED_BLOCK)
SOLID_KINDS = frozenset((GROUND, TUBE, *BLOCK_KINDS))  # hill tops are solid from above only


def action_keys(action: int) -> tuple[int, bool, bool]:
    """(horizontal: 0 none, 1 LEFT, 2 RIGHT; JUMP; RUN) of an action 0 .. 11."""
    return action % 3, action // 3 % 2 == 1, action >= 6


class Body:
    """A moving box: (x, y) is the middle of its feet."""

    def __init__(self, x: float, y: float, half_width: int, height: int) -> None:
        self.x = x
        self.y = y
        self.xa = 0.0
        self.ya = 0.0
        self.half_width = half_width
        self.height = height
        self.on_ground = False
        self.facing = 1
        self.alive = True


class Mario(Body):
    """Mario: a body with a mode, jump state and key memory."""

    def __init__(self, x: float, y: float, mode: int) -> None:
        super().__init__(x, y, MARIO_HALF_WIDTH, SMALL_HEIGHT)
        self.mode = mode
        self.was_on_ground = False
        self.may_jump = False  # on ground and JUMP not held on the last tick
        self.can_shoot = False  # RUN not held on the last tick
        self.jump_time = 0
        self.invulnerable = 0
        self.set_mode(mode)

    def set_mode(self, mode: int) -> None:
        """Change mode; big and fire Mario are 24 pixels tall."""
        self.mode = mode
        self.height = SMALL_HEIGHT if mode == SMALL else BIG_HEIGHT


class Enemy(Body):
    """A Goomba or a tube flower; ``spawn`` is its row in the level's spawn table (-1: none)."""

    def __init__(self, kind: int, x: float, y: float, facing: int, spawn: int = -1) -> None:
        super().__init__(x, y, ENEMY_HALF_WIDTH, ENEMY_HEIGHT)
        self.kind = kind
        self.facing = facing
        self.spawn = spawn
        self.base_y = y  # a flower's hidden position
        self.phase = 0  # a flower's cycle: 0 hidden, 1 rising, 2 out, 3 sinking
        self.timer = 0


class Fireball(Body):
    """A bouncing fireball."""

    def __init__(self, x: float, y: float, facing: int) -> None:
        super().__init__(x, y, FIREBALL_HALF_WIDTH, FIREBALL_HEIGHT)
        self.facing = facing
        self.xa = facing * FIREBALL_SPEED
        self.ya = 4.0


def trunc_cell(pixel: float) -> int:
    """The cell index of a pixel coordinate, truncated toward zero as the original does."""
    return int(pixel / CELL)


class MarioGame:
    """One episode's state. Attributes are plain, for hand-built scenes in tests."""

    def __init__(self, level: Level, mode: int) -> None:
        self.cells = level.cells.copy()
        self.spawns = [(int(kind), int(column), int(row)) for kind, column, row in level.spawns]
        self.spawn_state = np.zeros(len(level.spawns), dtype=np.int8)
        self.next_spawn = 0  # spawns come in column order
        self.enemies: list[Enemy] = []
        self.fireballs: list[Fireball] = []
        self.mario = Mario(START_X, level.start_floor * CELL - 1.0, mode)
        self.prev_x = self.prev_y = 0.0
        self.place_mario(self.mario.x, self.mario.y)
        self.bonus = 0
        self.ticks = 0
        self.status = RUNNING
        self.timed_out = False

    @classmethod
    def flat(cls, floor: int = 13, mode: int = SMALL) -> MarioGame:
        """A scene on flat ground from row ``floor`` down, with no enemies."""
        cells = np.zeros((LEVEL_LENGTH, LEVEL_HEIGHT), dtype=np.uint8)
        cells[:, floor:] = GROUND
        return cls(Level(cells, np.zeros((0, 3), dtype=np.int16), [], floor), mode)

    def place_mario(self, x: float, y: float, *, mode: int | None = None, on_ground: bool = True) -> Mario:
        """Put Mario at (x, y) at rest; ``prev`` positions follow so he counts as still.

        On the ground he keeps a small downward speed, as a landed body does in the original
        (it decays but stays positive), so that the next tick finds the ground under him.
        """
        mario = self.mario
        mario.x, mario.y, mario.xa = float(x), float(y), 0.0
        mario.ya = RESTING_SPEED if on_ground else 0.0
        mario.on_ground = mario.was_on_ground = on_ground
        if mode is not None:
            mario.set_mode(mode)
        self.prev_x, self.prev_y = mario.x, mario.y
        return mario

    def add_enemy(self, kind: int, x: float, y: float, facing: int = -1) -> Enemy:
        """An active enemy with its feet at (x, y)."""
        enemy = Enemy(kind, float(x), float(y), facing)
        self.enemies.append(enemy)
        return enemy

    def tick(self, action: int) -> int:
        """Play one tick with ``action`` (0 .. 11); returns the change in bonus points."""
        before = self.bonus
        if self.status != RUNNING:
            return 0
        self.ticks += 1
        self.prev_x, self.prev_y = self.mario.x, self.mario.y
        if self.ticks >= MAX_TICKS:
            self.timed_out = True
            die(self)
            return self.bonus - before
        activate_spawns(self)
        move_others(self)
        move_mario(self, action)
        check_contacts(self)
        remove_out_of_view(self)
        return self.bonus - before


# --- cells and collisions --------------------------------------------------------------


def cell_at(cells: np.ndarray, cx: int, cy: int) -> int:
    """The cell kind at (cx, cy): empty above the level, edge cells repeated beyond the sides."""
    if cy < 0:
        return EMPTY
    return int(cells[min(max(cx, 0), LEVEL_LENGTH - 1), min(cy, LEVEL_HEIGHT - 1)])


def blocking(kind: int, ya: float) -> bool:
    """Whether a cell kind stops a body moving with y-speed ``ya`` (hill tops only from above)."""
    return kind in SOLID_KINDS or (kind == HILL_TOP and ya > 0)


def probe(game: MarioGame, body: Body, px: float, py: float, ya: float) -> bool:
    """Whether the point blocks ``body``; Mario collects coins he touches and bumps blocks he hits."""
    cx, cy = trunc_cell(px), trunc_cell(py)
    if cx == trunc_cell(body.x) and cy == trunc_cell(body.y):
        return False  # a body is never blocked by the cell it stands in (hill tops from below)
    kind = cell_at(game.cells, cx, cy)
    if body is game.mario and kind == COIN and 0 <= cx < LEVEL_LENGTH and cy < LEVEL_HEIGHT:
        game.cells[cx, cy] = EMPTY
        game.bonus += COIN_BONUS
    stops = blocking(kind, ya)
    if stops and ya < 0 and body is game.mario:
        bump(game, cx, cy)
    return stops


def try_move(game: MarioGame, body: Body, xa: float, ya: float) -> bool:
    """Move by (xa, ya) in steps of at most 8 pixels; on a collision snap to the cell and say False."""
    for step in (MAX_STEP, -MAX_STEP):
        while xa * step > 0 and abs(xa) > MAX_STEP:
            if not try_move(game, body, step, 0.0):
                return False
            xa -= step
        while ya * step > 0 and abs(ya) > MAX_STEP:
            if not try_move(game, body, 0.0, step):
                return False
            ya -= step
    if collides(game, body, xa, ya):
        snap(game, body, xa, ya)
        return False
    body.x += xa
    body.y += ya
    return True


def collides(game: MarioGame, body: Body, xa: float, ya: float) -> bool:
    """Whether the box moved by (xa, ya) overlaps a blocking cell at its probe points."""
    x, y, w, h = body.x + xa, body.y + ya, body.half_width, body.height
    hit = False
    if ya > 0:  # feet corners, first without the hill-top rule, then one pixel lower with it
        hit = (
            probe(game, body, x - w, y, 0.0)
            or probe(game, body, x + w, y, 0.0)
            or probe(game, body, x - w, y + 1, ya)
            or probe(game, body, x + w, y + 1, ya)
        )
    if ya < 0:  # head: middle, then corners
        hit = probe(game, body, x, y - h, ya) or probe(game, body, x - w, y - h, ya)
        hit = hit or probe(game, body, x + w, y - h, ya)
    if xa != 0:  # the leading side at head, waist and feet; all three are probed (coins)
        side = x + w if xa > 0 else x - w
        hits = [probe(game, body, side, y - h, ya), probe(game, body, side, y - h / 2, ya)]
        hits.append(probe(game, body, side, y, ya))
        hit = hit or any(hits)
    return hit


def snap(game: MarioGame, body: Body, xa: float, ya: float) -> None:
    """Put a blocked body against the cell it hit and stop it in that direction."""
    w, h = body.half_width, body.height
    if xa < 0:
        body.x, body.xa = float(trunc_cell(body.x - w) * CELL + w), 0.0
    if xa > 0:
        body.x, body.xa = float((trunc_cell(body.x + w) + 1) * CELL - w - 1), 0.0
    if ya < 0:
        body.y, body.ya = float(trunc_cell(body.y - h) * CELL + h), 0.0
        if isinstance(body, Mario):
            body.jump_time = 0
    if ya > 0:
        feet = body.y - 1 if body is game.mario else body.y
        body.y = float((trunc_cell(feet) + 1) * CELL - 1)
        body.on_ground = True


# --- blocks and power-ups --------------------------------------------------------------


def bump(game: MarioGame, cx: int, cy: int) -> None:
    """Mario's head hits cell (cx, cy): blocks give what they hide, big Mario breaks bricks."""
    kind = cell_at(game.cells, cx, cy)
    if kind in (BRICK_COIN, BRICK_POWER):
        game.bonus += HIDDEN_BLOCK_BONUS
    if kind in (QUESTION_COIN, BRICK_COIN):
        game.bonus += COIN_BONUS
    if kind in (QUESTION_POWER, BRICK_POWER):
        grant_power_up(game)
    if kind in (QUESTION_COIN, QUESTION_POWER, BRICK_COIN, BRICK_POWER):
        game.cells[cx, cy] = USED_BLOCK
    elif kind == BRICK and game.mario.mode != SMALL:
        game.cells[cx, cy] = EMPTY
    elif kind != BRICK:
        return
    bump_above(game, cx, cy)


def grant_power_up(game: MarioGame) -> None:
    """A block's power-up, collected at once: a mushroom for small Mario, else a fire flower."""
    mario = game.mario
    if mario.mode == SMALL:
        mario.set_mode(BIG)
        game.bonus += MUSHROOM_BONUS
    else:
        mario.set_mode(FIRE)
        game.bonus += FLOWER_BONUS


def bump_above(game: MarioGame, cx: int, cy: int) -> None:
    """A bumped block collects a coin on it and knocks out enemies standing on it (no bonus)."""
    if cy > 0 and game.cells[cx, cy - 1] == COIN:
        game.cells[cx, cy - 1] = EMPTY
        game.bonus += COIN_BONUS
    left = cx * CELL
    for enemy in game.enemies:
        on_block = enemy.x + enemy.half_width > left and enemy.x - enemy.half_width < left + CELL
        if enemy.alive and on_block and trunc_cell(enemy.y - 1) == cy - 1:
            kill(game, enemy)


# --- Mario -----------------------------------------------------------------------------


def move_mario(game: MarioGame, action: int) -> None:
    """Mario's tick: keys, jump, fire, then the move and the speed updates."""
    mario = game.mario
    horizontal, jump, run = action_keys(action)
    if mario.invulnerable > 0:
        mario.invulnerable -= 1
    mario.was_on_ground = mario.on_ground
    if mario.xa > 2:
        mario.facing = 1
    if mario.xa < -2:
        mario.facing = -1
    apply_jump(mario, jump)
    apply_walk(mario, horizontal, RUN_ACCELERATION if run else WALK_ACCELERATION)
    if run and mario.can_shoot and mario.mode == FIRE and live_fireballs(game) < MAX_FIREBALLS:
        throw_fireball(game)
    mario.can_shoot = not run
    mario.may_jump = mario.on_ground and not jump
    if abs(mario.xa) < SNAP_SPEED:
        mario.xa = 0.0
    mario.on_ground = False
    try_move(game, mario, mario.xa, 0.0)
    try_move(game, mario, 0.0, mario.ya)
    keep_in_level(game)
    update_speeds(mario)


def apply_jump(mario: Mario, jump: bool) -> None:
    """A new jump from the ground, the boost while JUMP is held, or its end on release."""
    if not jump:
        mario.jump_time = 0
    elif mario.on_ground and mario.may_jump:
        mario.jump_time = JUMP_TIME
        mario.ya = JUMP_TIME * JUMP_SPEED
        mario.on_ground = False
    elif mario.jump_time > 0:
        mario.ya = mario.jump_time * JUMP_SPEED
        mario.jump_time -= 1


def apply_walk(mario: Mario, horizontal: int, acceleration: float) -> None:
    """LEFT or RIGHT accelerates and turns Mario."""
    if horizontal == 1:
        mario.xa -= acceleration
        mario.facing = -1
    elif horizontal == 2:
        mario.xa += acceleration
        mario.facing = 1


def keep_in_level(game: MarioGame) -> None:
    """Walls at both ends; passing the exit column wins."""
    mario = game.mario
    if mario.x < 0:
        mario.x, mario.xa = 0.0, 0.0
    if mario.x > EXIT_COLUMN * CELL:
        win(game)
    if mario.x > LEVEL_LENGTH * CELL:
        mario.x, mario.xa = float(LEVEL_LENGTH * CELL), 0.0


def update_speeds(mario: Mario) -> None:
    """Damping after the move, and gravity while airborne."""
    mario.ya *= Y_DAMPING
    mario.xa *= X_DAMPING
    if not mario.on_ground:
        mario.ya += GRAVITY


def live_fireballs(game: MarioGame) -> int:
    """Fireballs still flying."""
    return sum(1 for fireball in game.fireballs if fireball.alive)


def throw_fireball(game: MarioGame) -> None:
    """A fireball from Mario's hand, moving at once."""
    mario = game.mario
    fireball = Fireball(mario.x + mario.facing * 6, mario.y - 20, mario.facing)
    game.fireballs.append(fireball)
    move_fireball(game, fireball)


def hurt(game: MarioGame) -> None:
    """An enemy touches Mario: down one mode with 32 ticks of invulnerability, or death if small."""
    mario = game.mario
    if mario.invulnerable > 0 or game.status != RUNNING:
        return
    if mario.mode == SMALL:
        die(game)
        return
    mario.set_mode(mario.mode - 1)
    mario.invulnerable = INVULNERABLE_TICKS
    game.bonus += HURT_PENALTY


def stomp(game: MarioGame, enemy: Enemy) -> None:
    """Mario lands on an enemy: it dies (+10) and he bounces as from a jump of time 8."""
    mario = game.mario
    kill(game, enemy)
    game.bonus += STOMP_BONUS
    try_move(game, mario, 0.0, enemy.y - enemy.height / 2 - mario.y)
    mario.jump_time = STOMP_JUMP_TIME
    mario.ya = STOMP_JUMP_TIME * JUMP_SPEED
    mario.on_ground = False
    mario.invulnerable = 1  # no hurt from another enemy in the same tick


def win(game: MarioGame) -> None:
    """Mario passed the exit."""
    if game.status == RUNNING:
        game.status = WON
        game.bonus += WIN_BONUS


def die(game: MarioGame) -> None:
    """Mario dies (time-out included)."""
    if game.status == RUNNING:
        game.status = DEAD
        game.bonus += DEATH_PENALTY


# --- enemies and fireballs -------------------------------------------------------------


def camera_x(mario_x: float) -> float:
    """The left edge of the view, centred on Mario and kept inside the level."""
    return min(max(mario_x - VIEW_WIDTH / 2, 0.0), float(LEVEL_LENGTH * CELL - VIEW_WIDTH))


def activate_spawns(game: MarioGame) -> None:
    """Enemies come to life, once each, as the right edge of the view (plus a cell) reaches them.

    The view slides at most a few pixels a tick and starts at the level's left end, so every
    spawn left of the view has already been activated: a pointer into the column-sorted spawn
    table is all the bookkeeping needed.
    """
    last = int(camera_x(game.mario.x) + VIEW_WIDTH) // CELL + 1
    while game.next_spawn < len(game.spawns) and game.spawns[game.next_spawn][1] <= last:
        index = game.next_spawn
        kind, column, row = game.spawns[index]
        game.spawn_state[index] = ACTIVE
        game.enemies.append(spawned_enemy(game, kind, column, row, index))
        game.next_spawn += 1


def spawned_enemy(game: MarioGame, kind: int, column: int, row: int, index: int) -> Enemy:
    """A Goomba walks toward Mario from its cell's floor; a flower hides in its tube."""
    if kind == FLOWER:
        return Enemy(FLOWER, column * CELL + CELL, row * CELL + FLOWER_RISE, 1, index)
    middle = column * CELL + CELL / 2
    facing = -1 if middle > game.mario.x + 16 else 1
    return Enemy(GOOMBA, middle, row * CELL + CELL - 1, facing, index)


def move_others(game: MarioGame) -> None:
    """Every live enemy and fireball moves."""
    for enemy in game.enemies:
        if enemy.alive:
            (move_flower if enemy.kind == FLOWER else move_goomba)(game, enemy)
    for fireball in game.fireballs:
        if fireball.alive:
            move_fireball(game, fireball)


def move_goomba(game: MarioGame, goomba: Enemy) -> None:
    """Walk at 1.75 px a tick, turn at walls, fall with gravity 2."""
    goomba.xa = goomba.facing * GOOMBA_SPEED
    if not try_move(game, goomba, goomba.xa, 0.0):
        goomba.facing = -goomba.facing
    goomba.on_ground = False
    try_move(game, goomba, 0.0, goomba.ya)
    goomba.ya *= Y_DAMPING
    goomba.xa *= X_DAMPING
    if not goomba.on_ground:
        goomba.ya += ENEMY_GRAVITY


def move_flower(game: MarioGame, flower: Enemy) -> None:
    """Hide, rise 1 px a tick, stay out, sink; it will not rise while Mario is close."""
    flower.timer += 1
    if flower.phase == 0:
        if flower.timer >= FLOWER_WAIT and abs(game.mario.x - flower.x) > FLOWER_SHY:
            flower.phase, flower.timer = 1, 0
    elif flower.phase == 1:
        flower.y -= 1
        if flower.y <= flower.base_y - FLOWER_RISE:
            flower.phase, flower.timer = 2, 0
    elif flower.phase == 2:
        if flower.timer >= FLOWER_SHOW:
            flower.phase, flower.timer = 3, 0
    else:
        flower.y += 1
        if flower.y >= flower.base_y:
            flower.phase, flower.timer = 0, 0


def move_fireball(game: MarioGame, fireball: Fireball) -> None:
    """Fly at 8 px a tick, bounce on the ground, burn out on a wall."""
    fireball.xa = fireball.facing * FIREBALL_SPEED
    if not try_move(game, fireball, fireball.xa, 0.0):
        fireball.alive = False
        return
    fireball.on_ground = False
    try_move(game, fireball, 0.0, fireball.ya)
    if fireball.on_ground:
        fireball.ya = FIREBALL_BOUNCE
    fireball.ya *= FIREBALL_DAMPING
    if not fireball.on_ground:
        fireball.ya += FIREBALL_GRAVITY


def kill(game: MarioGame, enemy: Enemy) -> None:
    """An enemy is gone for good."""
    enemy.alive = False
    if enemy.spawn >= 0:
        game.spawn_state[enemy.spawn] = GONE


def check_contacts(game: MarioGame) -> None:
    """Enemies against Mario, then fireballs against enemies."""
    for enemy in game.enemies:
        if enemy.alive and game.status == RUNNING:
            touch_mario(game, enemy)
    for fireball in game.fireballs:
        for enemy in game.enemies:
            if fireball.alive and enemy.alive and fireball_hits(fireball, enemy):
                kill(game, enemy)  # no bonus for a fireball kill
                fireball.alive = False


def touch_mario(game: MarioGame, enemy: Enemy) -> None:
    """Overlap with Mario: a stomp if he falls onto it from above its feet, else he is hurt."""
    mario = game.mario
    xd, yd = mario.x - enemy.x, mario.y - enemy.y
    reach = enemy.half_width * 2 + 4
    if not (-reach < xd < reach and -enemy.height < yd < mario.height):
        return
    if mario.ya > 0 and yd <= 0 and not (mario.on_ground and mario.was_on_ground):
        stomp(game, enemy)
    else:
        hurt(game)


def fireball_hits(fireball: Fireball, enemy: Enemy) -> bool:
    """Whether a fireball overlaps an enemy."""
    xd, yd = fireball.x - enemy.x, fireball.y - enemy.y
    return -CELL < xd < CELL and -enemy.height < yd < fireball.height


def remove_out_of_view(game: MarioGame) -> None:
    """Enemies and fireballs more than 64 px outside the view are removed and never come back."""
    cam = camera_x(game.mario.x)
    for body in [*game.enemies, *game.fireballs]:
        xd = body.x - cam
        out = xd < -VIEW_MARGIN or xd > VIEW_WIDTH + VIEW_MARGIN or body.y > LEVEL_HEIGHT * CELL + VIEW_MARGIN
        if body.alive and out:
            if isinstance(body, Enemy):
                kill(game, body)
            else:
                body.alive = False
    game.enemies = [enemy for enemy in game.enemies if enemy.alive]
    game.fireballs = [fireball for fireball in game.fireballs if fireball.alive]

"""What a participant's Mario file may import: action names, state fields, and small helpers.

The state is the 10 integers ``observe`` describes; these names say which is which and read
the bit fields (enemy rings, obstacles) without bit arithmetic.
"""

from __future__ import annotations

from app.rl.domains.mario.game import action_keys
from app.rl.domains.mario.observe import NO_ENEMY, RANGES, is_state

# The 12 actions: {nothing, LEFT, RIGHT} x {JUMP or not} x {RUN (and fire) or not}.
(
    NOTHING,
    LEFT,
    RIGHT,
    JUMP,
    LEFT_JUMP,
    RIGHT_JUMP,
    RUN,
    LEFT_RUN,
    RIGHT_RUN,
    JUMP_RUN,
    LEFT_JUMP_RUN,
    RIGHT_JUMP_RUN,
) = range(12)
ACTION_NAMES = (
    "NOTHING",
    "LEFT",
    "RIGHT",
    "JUMP",
    "LEFT+JUMP",
    "RIGHT+JUMP",
    "RUN",
    "LEFT+RUN",
    "RIGHT+RUN",
    "JUMP+RUN",
    "LEFT+JUMP+RUN",
    "RIGHT+JUMP+RUN",
)

# Where each state field is.
CAN_JUMP, ON_GROUND, ABLE_TO_SHOOT, DIRECTION, CLOSE_ENEMIES, MID_ENEMIES = range(6)
FAR_ENEMIES, OBSTACLES, ENEMY_DX, ENEMY_DY = range(6, 10)

ENEMY_DIRECTIONS = ("up-left", "down-left", "left", "up-right", "down-right", "right", "up", "down")
"""The direction of each bit of an enemy ring (bit 0 first)."""

__all__ = [
    "ABLE_TO_SHOOT",
    "ACTION_NAMES",
    "CAN_JUMP",
    "CLOSE_ENEMIES",
    "DIRECTION",
    "ENEMY_DIRECTIONS",
    "ENEMY_DX",
    "ENEMY_DY",
    "FAR_ENEMIES",
    "JUMP",
    "JUMP_RUN",
    "LEFT",
    "LEFT_JUMP",
    "LEFT_JUMP_RUN",
    "LEFT_RUN",
    "MID_ENEMIES",
    "NOTHING",
    "NO_ENEMY",
    "OBSTACLES",
    "ON_GROUND",
    "RANGES",
    "RIGHT",
    "RIGHT_JUMP",
    "RIGHT_JUMP_RUN",
    "RIGHT_RUN",
    "RUN",
    "action_of",
    "enemies_in",
    "is_state",
    "keys_of",
    "nearest_enemy",
    "obstacle_rows",
]


def keys_of(action: int) -> tuple[str | None, bool, bool]:
    """(``"left"``, ``"right"`` or None; JUMP held; RUN held) of an action."""
    horizontal, jump, run = action_keys(action)
    return (None, "left", "right")[horizontal], jump, run


def action_of(horizontal: str | None, jump: bool = False, run: bool = False) -> int:
    """The action of those keys: ``action_of("right", jump=True)`` is RIGHT_JUMP."""
    sides = {None: 0, "left": 1, "right": 2}
    if horizontal not in sides:
        raise ValueError(f"horizontal must be 'left', 'right' or None, not {horizontal!r}")
    return sides[horizontal] + 3 * bool(jump) + 6 * bool(run)


def enemies_in(ring: int) -> set[str]:
    """The directions an enemy ring's bits name: ``enemies_in(state[CLOSE_ENEMIES])``."""
    return {name for bit, name in enumerate(ENEMY_DIRECTIONS) if ring >> bit & 1}


def obstacle_rows(obstacles: int) -> list[int]:
    """Rows (0 = Mario's feet, up to 3 above) of the solid cells just right of Mario."""
    return [row for row in range(4) if obstacles >> row & 1]


def nearest_enemy(state: tuple[int, ...]) -> tuple[int, int] | None:
    """The nearest enemy's (dx, dy) in units of 13 pixels (-10 .. 10), or None if none is near.

    dx > 0: the enemy is to the right; dy > 0: below Mario (y grows downward).
    """
    dx, dy = state[ENEMY_DX], state[ENEMY_DY]
    if dx == NO_ENEMY or dy == NO_ENEMY:
        return None
    return dx - 10, dy - 10

"""Simple Robotic Soccer on an 8 x 8 field (Littman 1994, enlarged), as the study ran it.

Description:
    Two players on an 8 x 8 playing area, a goal on each side beside the middle two rows
    (rows 3 and 4). The learner attacks the right goal, a hand-coded opponent the left one.
    Both choose from the same state; the two moves execute in random order.

Actions:
    0 UP (y - 1), 1 DOWN (y + 1), 2 LEFT (x - 1), 3 RIGHT (x + 1), 4 STAY.

Observations:
    ``(me_x, me_y, opp_x, opp_y, i_have_ball)``: columns 0-7, rows 0-7 (0 at the top),
    ``i_have_ball`` 1 when the learner holds the ball. 8**4 * 2 = 8,192 states.

Reward:
    +1 when the learner scores, -1 when the opponent does, 0 otherwise.

Episode end:
    Terminated on a goal; truncated (a draw) after 81 joint moves without one.

Version history:
    v1: the study's rules; the opponent picks its target goal row at random on every move.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

WIDTH = 8
HEIGHT = 8
GOAL_ROWS = (3, 4)
MAX_MOVES = 81
UP, DOWN, LEFT, RIGHT, STAY = 0, 1, 2, 3, 4
ACTIONS = (UP, DOWN, LEFT, RIGHT, STAY)
ACTION_NAMES = ("UP", "DOWN", "LEFT", "RIGHT", "STAY")
N_ACTIONS = 5
N_STATES = WIDTH * HEIGHT * WIDTH * HEIGHT * 2
LEARNER_START = (1, 4)
OPPONENT_START = (6, 3)
DELTAS = ((0, -1), (0, 1), (-1, 0), (1, 0), (0, 0))
MIRROR_ACTION = (DOWN, UP, LEFT, RIGHT, STAY)

State = tuple[int, int, int, int, int]


def in_bounds(x: int, y: int) -> bool:
    """Whether (x, y) is a cell of the playing area."""
    return 0 <= x < WIDTH and 0 <= y < HEIGHT


def manhattan(x1: int, y1: int, x2: int, y2: int) -> int:
    """Manhattan distance between two cells."""
    return abs(x1 - x2) + abs(y1 - y2)


def is_state(state: object) -> bool:
    """Whether ``state`` is a valid soccer state tuple."""
    if not isinstance(state, tuple) or len(state) != 5:
        return False
    if not all(isinstance(v, int | np.integer) and not isinstance(v, bool) for v in state):
        return False
    me_x, me_y, opp_x, opp_y, ball = state
    return in_bounds(me_x, me_y) and in_bounds(opp_x, opp_y) and ball in (0, 1)


def encode(state: State) -> int:
    """The state's index in 0 .. N_STATES - 1."""
    me_x, me_y, opp_x, opp_y, ball = state
    return (((me_x * HEIGHT + me_y) * WIDTH + opp_x) * HEIGHT + opp_y) * 2 + ball


def decode(index: int) -> State:
    """The state tuple of an index."""
    index, ball = divmod(index, 2)
    index, opp_y = divmod(index, HEIGHT)
    index, opp_x = divmod(index, WIDTH)
    me_x, me_y = divmod(index, HEIGHT)
    return (me_x, me_y, opp_x, opp_y, ball)


def mirror(state: State) -> State:
    """The state reflected top to bottom (the goals are symmetric about rows 3 and 4)."""
    me_x, me_y, opp_x, opp_y, ball = state
    return (me_x, HEIGHT - 1 - me_y, opp_x, HEIGHT - 1 - opp_y, ball)


def mirror_action(action: int) -> int:
    """The action that matches ``action`` in the mirrored state (UP and DOWN swap)."""
    return MIRROR_ACTION[action]


def shift(state: State, dx: int, dy: int) -> State | None:
    """Both players moved by (dx, dy) together, or None if either leaves the field."""
    me_x, me_y, opp_x, opp_y, ball = state
    moved = (me_x + dx, me_y + dy, opp_x + dx, opp_y + dy, ball)
    if in_bounds(moved[0], moved[1]) and in_bounds(moved[2], moved[3]):
        return moved
    return None


def potential(state: State, goal_row: int | None = None) -> float:
    """Experiment 1's potential: 1 / distance to a goal cell with the ball, else -distance / 15.

    The goal cell is the one past the last column in the nearer goal row, or in
    ``goal_row`` when given (the study's code picked that row at random on every call).
    """
    me_x, me_y, opp_x, opp_y, ball = state
    if ball:
        if goal_row is None:
            row_gap = min(abs(me_y - GOAL_ROWS[0]), abs(me_y - GOAL_ROWS[1]))
        else:
            row_gap = abs(me_y - goal_row)
        return 1.0 / ((WIDTH - me_x) + row_gap)
    return -manhattan(me_x, me_y, opp_x, opp_y) / 15.0


def opponent_action(state: State, rng: np.random.Generator, avoid_collisions: bool = False) -> int:
    """The hand-coded opponent: attack with the ball (vertical first), chase without it.

    With the ball it draws a goal row at random on every call, as the study's code did.
    ``avoid_collisions`` (the paper's footnote) makes an attacking move that would bump
    into the learner turn aside to the other axis, or stay.
    """
    me_x, me_y, opp_x, opp_y, ball = state
    if not ball:
        goal_row = GOAL_ROWS[int(rng.random() * 2)]
        move = _toward(opp_x, opp_y, -1, goal_row)
        if avoid_collisions:
            move = _sidestep(state, move, goal_row)
        return move
    return _toward(opp_x, opp_y, me_x, me_y)


def _toward(x: int, y: int, target_x: int, target_y: int) -> int:
    """Vertical first, then horizontal; never STAY (LEFT when already level)."""
    if target_y < y:
        return UP
    if target_y > y:
        return DOWN
    return RIGHT if target_x > x else LEFT


def _sidestep(state: State, move: int, goal_row: int) -> int:
    """An attacking move that does not bump into the learner."""
    me_x, me_y, opp_x, opp_y, _ = state
    dx, dy = DELTAS[move]
    if (opp_x + dx, opp_y + dy) != (me_x, me_y):
        return move
    other = LEFT if move in (UP, DOWN) else (UP if goal_row < opp_y else DOWN)
    odx, ody = DELTAS[other]
    target = (opp_x + odx, opp_y + ody)
    if target != (me_x, me_y) and in_bounds(*target):
        return other
    return STAY


@dataclass
class Field:
    """Mutable positions of one game: the rules act on this."""

    me_x: int
    me_y: int
    opp_x: int
    opp_y: int
    ball: int  # 1: the learner holds the ball

    def state(self) -> State:
        """The learner's observation."""
        return (self.me_x, self.me_y, self.opp_x, self.opp_y, self.ball)


def move_learner(field: Field, action: int) -> int:
    """Execute the learner's move; +1 if it scored."""
    if action == RIGHT and field.ball and field.me_x == WIDTH - 1 and field.me_y in GOAL_ROWS:
        return 1
    dx, dy = DELTAS[action]
    x, y = field.me_x + dx, field.me_y + dy
    if action == STAY or not in_bounds(x, y):
        return 0
    if (x, y) == (field.opp_x, field.opp_y):
        field.ball = 0
        return 0
    field.me_x, field.me_y = x, y
    return 0


def move_opponent(field: Field, action: int) -> int:
    """Execute the opponent's move; -1 if it scored."""
    if action == LEFT and not field.ball and field.opp_x == 0 and field.opp_y in GOAL_ROWS:
        return -1
    dx, dy = DELTAS[action]
    x, y = field.opp_x + dx, field.opp_y + dy
    if action == STAY or not in_bounds(x, y):
        return 0
    if (x, y) == (field.me_x, field.me_y):
        field.ball = 1
        return 0
    field.opp_x, field.opp_y = x, y
    return 0


def play_turn(field: Field, action: int, opp_action: int, learner_first: bool) -> int:
    """Both moves in the drawn order; the game stops at the first goal."""
    if learner_first:
        return move_learner(field, action) or move_opponent(field, opp_action)
    return move_opponent(field, opp_action) or move_learner(field, action)


class SoccerEnv:
    """Gymnasium-style environment of the soccer game against the hand-coded opponent.

    Randomness comes only from the generator given to ``reset`` (or made from its seed),
    drawn in the same order as the compiled path: the ball coin at reset; per step the
    opponent's goal row (when it holds the ball), then the order coin.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, avoid_collisions: bool = False, max_moves: int = MAX_MOVES) -> None:
        self.avoid_collisions = avoid_collisions
        self.max_moves = max_moves
        self.rng = np.random.default_rng()
        self.field = Field(*LEARNER_START, *OPPONENT_START, 0)
        self.moves = 0

    def reset(
        self, *, seed: int | None = None, rng: np.random.Generator | None = None
    ) -> tuple[State, dict[str, Any]]:
        """Start a game: fixed positions, the ball to either player with probability 1/2."""
        if rng is not None:
            self.rng = rng
        elif seed is not None:
            self.rng = np.random.default_rng(seed)
        ball = 1 if self.rng.random() < 0.5 else 0
        self.field = Field(*LEARNER_START, *OPPONENT_START, ball)
        self.moves = 0
        return self.field.state(), {}

    def step(self, action: int) -> tuple[State, float, bool, bool, dict[str, Any]]:
        """One joint move: the learner's ``action`` and the opponent's, in random order."""
        if action not in ACTIONS:
            raise ValueError(f"action must be one of {ACTIONS}, got {action!r}")
        opp = opponent_action(self.field.state(), self.rng, self.avoid_collisions)
        learner_first = self.rng.random() < 0.5
        reward = play_turn(self.field, action, opp, learner_first)
        self.moves += 1
        terminated = reward != 0
        truncated = not terminated and self.moves >= self.max_moves
        return self.field.state(), float(reward), terminated, truncated, {"opponent": opp}

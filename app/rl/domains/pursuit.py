"""Pursuit (Benda 1985) on a 20 x 20 grid, as implemented by Brys et al. and the study.

Description:
    Two learning predators chase one prey on a bounded 20 x 20 grid. Each episode places
    the three at random on distinct cells. Every iteration the prey moves, then predator 1,
    then predator 2. A predator moving onto the prey catches it; any other move onto an
    occupied cell is cancelled, and a move off the grid is ignored.

Actions:
    0 UP (y - 1), 1 DOWN (y + 1), 2 LEFT (x - 1), 3 RIGHT (x + 1), 4 STAY.

Observations:
    Per predator ``(x_self - x_other, y_self - y_other, x_self - x_prey, y_self - y_prey)``,
    each in -19 .. 19: 39**4 = 2,313,441 states. The environment returns both predators'
    observations as a pair.

Reward:
    +1 to both predators on capture, 0 otherwise.

Episode end:
    Terminated on capture; truncated after 5,000 iterations. Score: iterations to capture
    (lower is better).

Version history:
    v1: the study's rules; the prey flees with probability 0.8 (maximising the sum of
    Euclidean distances to both predators, ties random) and acts at random otherwise.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

SIZE = 20
SPAN = 2 * SIZE - 1  # each delta lies in -19 .. 19
MAX_ITERATIONS = 5000
PREY_RANDOM = 0.2
UP, DOWN, LEFT, RIGHT, STAY = 0, 1, 2, 3, 4
ACTIONS = (UP, DOWN, LEFT, RIGHT, STAY)
ACTION_NAMES = ("UP", "DOWN", "LEFT", "RIGHT", "STAY")
N_ACTIONS = 5
N_STATES = SPAN**4
DELTAS = ((0, -1), (0, 1), (-1, 0), (1, 0), (0, 0))
# Quarter turn clockwise on screen (y grows downward): UP -> RIGHT -> DOWN -> LEFT -> UP.
ROTATE_ACTION = (RIGHT, LEFT, UP, DOWN, STAY)
MIRROR_X_ACTION = (UP, DOWN, RIGHT, LEFT, STAY)
MIRROR_Y_ACTION = (DOWN, UP, LEFT, RIGHT, STAY)

State = tuple[int, int, int, int]
Cell = tuple[int, int]


def in_bounds(x: int, y: int) -> bool:
    """Whether (x, y) is a cell of the grid."""
    return 0 <= x < SIZE and 0 <= y < SIZE


def manhattan(dx: int, dy: int) -> int:
    """Manhattan length of a delta, e.g. ``manhattan(state[2], state[3])`` to the prey."""
    return abs(dx) + abs(dy)


def is_state(state: object) -> bool:
    """Whether ``state`` is a valid predator state tuple."""
    if not isinstance(state, tuple) or len(state) != 4:
        return False
    return all(
        isinstance(v, int | np.integer) and not isinstance(v, bool) and -SIZE < v < SIZE for v in state
    )


def encode(state: State) -> int:
    """The state's index in 0 .. N_STATES - 1."""
    a, b, c, d = (v + SIZE - 1 for v in state)
    return ((a * SPAN + b) * SPAN + c) * SPAN + d


def decode(index: int) -> State:
    """The state tuple of an index (plain arithmetic: it runs once per hook call)."""
    off = SIZE - 1
    return (
        index // SPAN**3 - off,
        index // SPAN**2 % SPAN - off,
        index // SPAN % SPAN - off,
        index % SPAN - off,
    )


def rotate(state: State, quarter_turns: int = 1) -> State:
    """The state turned clockwise on screen by ``quarter_turns`` (deltas (dx, dy) -> (-dy, dx))."""
    ox, oy, px, py = state
    for _ in range(quarter_turns % 4):
        ox, oy, px, py = -oy, ox, -py, px
    return (ox, oy, px, py)


def rotate_action(action: int, quarter_turns: int = 1) -> int:
    """The action matching ``action`` in the rotated state."""
    for _ in range(quarter_turns % 4):
        action = ROTATE_ACTION[action]
    return action


def mirror_x(state: State) -> State:
    """The state reflected left to right."""
    ox, oy, px, py = state
    return (-ox, oy, -px, py)


def mirror_y(state: State) -> State:
    """The state reflected top to bottom."""
    ox, oy, px, py = state
    return (ox, -oy, px, -py)


def observe(me: Cell, other: Cell, prey: Cell) -> State:
    """One predator's state from the three positions."""
    return (me[0] - other[0], me[1] - other[1], me[0] - prey[0], me[1] - prey[1])


def moved(cell: Cell, action: int) -> Cell:
    """The cell an action leads to, or the same cell if it leaves the grid."""
    dx, dy = DELTAS[action]
    x, y = cell[0] + dx, cell[1] + dy
    return (x, y) if in_bounds(x, y) else cell


def euclid(dx: int, dy: int) -> float:
    """Euclidean length of a delta (sqrt of the exact integer square sum)."""
    return math.sqrt(float(dx * dx + dy * dy))


def prey_action(prey: Cell, p1: Cell, p2: Cell, rng: np.random.Generator) -> int:
    """Random with probability 0.2, else the move maximising the distance sum (ties random)."""
    if rng.random() < PREY_RANDOM:
        return int(rng.random() * N_ACTIONS)
    best: list[int] = []
    best_value = -1.0
    for action in ACTIONS:
        x, y = prey_target(prey, action, p1, p2)
        value = euclid(x - p1[0], y - p1[1]) + euclid(x - p2[0], y - p2[1])
        if value > best_value:
            best, best_value = [action], value
        elif value == best_value:
            best.append(action)
    return best[int(rng.random() * len(best))]


def prey_target(prey: Cell, action: int, p1: Cell, p2: Cell) -> Cell:
    """Where the prey ends up: moves onto a predator or off the grid do not happen."""
    cell = moved(prey, action)
    return prey if cell in (p1, p2) else cell


def random_cell(rng: np.random.Generator) -> Cell:
    """A uniformly random cell."""
    index = int(rng.random() * SIZE * SIZE)
    return (index % SIZE, index // SIZE)


class PursuitEnv:
    """Gymnasium-style environment for the two predators (a parallel two-agent step).

    ``step((a1, a2))`` returns both observations, the shared reward, and the usual flags.
    ``info["captured_by"]`` names the predator (1 or 2) that caught the prey. ``move_prey``
    and ``move_predator`` play the same iteration move by move (``step`` is the two in turn).
    Randomness comes only from the generator: placement at reset (prey, predator 1,
    predator 2, redrawn until distinct), then per step the prey's draws.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, max_iterations: int = MAX_ITERATIONS) -> None:
        self.max_iterations = max_iterations
        self.rng = np.random.default_rng()
        self.prey: Cell = (0, 0)
        self.predators: list[Cell] = [(1, 0), (2, 0)]
        self.iterations = 0

    def reset(
        self, *, seed: int | None = None, rng: np.random.Generator | None = None
    ) -> tuple[tuple[State, State], dict[str, Any]]:
        """Place prey and predators at random on distinct cells."""
        if rng is not None:
            self.rng = rng
        elif seed is not None:
            self.rng = np.random.default_rng(seed)
        cells: list[Cell] = []
        while len(cells) < 3:
            cell = random_cell(self.rng)
            if cell not in cells:
                cells.append(cell)
        self.prey, self.predators = cells[0], [cells[1], cells[2]]
        self.iterations = 0
        return self.observations(), {}

    def observations(self) -> tuple[State, State]:
        """Both predators' states."""
        p1, p2 = self.predators
        return observe(p1, p2, self.prey), observe(p2, p1, self.prey)

    def observation(self, predator: int) -> State:
        """One predator's state (0: predator 1, 1: predator 2)."""
        return observe(self.predators[predator], self.predators[1 - predator], self.prey)

    def move_prey(self) -> None:
        """Start an iteration: the prey moves (drawing its numbers), and the iteration counts.

        With ``move_predator`` this plays an iteration piece by piece, for learners that
        observe and choose between the moves (the study's decision timing).
        """
        p1, p2 = self.predators
        self.prey = prey_target(self.prey, prey_action(self.prey, p1, p2, self.rng), p1, p2)
        self.iterations += 1

    def move_predator(self, predator: int, action: int) -> bool:
        """One predator (0 or 1) moves after the prey; True if it caught the prey."""
        if action not in ACTIONS:
            raise ValueError(f"action must be in {ACTIONS}, got {action!r}")
        target = moved(self.predators[predator], action)
        if target == self.prey:
            self.predators[predator] = target
            return True
        if target != self.predators[1 - predator]:
            self.predators[predator] = target
        return False

    @property
    def out_of_time(self) -> bool:
        """Whether the iteration cap is reached (the episode is truncated unless it just ended)."""
        return self.iterations >= self.max_iterations

    def step(self, actions: tuple[int, int]) -> tuple[tuple[State, State], float, bool, bool, dict[str, Any]]:
        """Prey, predator 1, predator 2 move in turn; a capture ends the iteration."""
        for action in actions:
            if action not in ACTIONS:
                raise ValueError(f"actions must be in {ACTIONS}, got {actions!r}")
        self.move_prey()
        captured_by = 0
        for i, action in enumerate(actions):
            if self.move_predator(i, action):
                captured_by = i + 1
                break
        terminated = captured_by > 0
        truncated = not terminated and self.out_of_time
        reward = 1.0 if terminated else 0.0
        info = {"captured_by": captured_by}
        return self.observations(), reward, terminated, truncated, info

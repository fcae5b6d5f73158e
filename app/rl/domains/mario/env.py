"""The Gymnasium-style Mario environment over the plain-Python game."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from app.rl.domains.mario.game import DEAD, MODE_NAMES, N_ACTIONS, RUNNING, WON, MarioGame
from app.rl.domains.mario.level import generate_level
from app.rl.domains.mario.observe import State, observe

N_LEVEL_SEEDS = 1_000_000
N_MODES = 3


def check_action(action: object) -> int:
    """The action as an int, or ValueError naming the valid ones."""
    if isinstance(action, bool) or not isinstance(action, int | np.integer) or not 0 <= action < N_ACTIONS:
        raise ValueError(f"action must be an int in 0 .. {N_ACTIONS - 1}, got {action!r}")
    return int(action)


class MarioEnv:
    """Mario, one agent acting on every tick.

    ``reset`` draws, from the generator and in this order, ``int(rng.random() * 1_000_000)``
    for the level seed and ``int(rng.random() * 3)`` for the starting mode (0 small, 1 big,
    2 fire): exactly two ``rng.random()`` calls. Nothing else is random: the level comes from
    the seed through the level module's own splitmix64, and the game itself draws nothing, so
    an episode is fixed by (level seed, mode, actions). The compiled twin relies on this.

    ``step`` returns the state, the reward (the change in bonus points), ``terminated`` on a
    win or a death (the time-out at 3,000 ticks is a death), ``truncated`` (always False) and
    ``info`` with ``score`` (the bonus total), ``mode``, ``x``, ``win``, ``death``,
    ``timeout``, ``ticks`` and ``level_seed``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self) -> None:
        self.rng = np.random.default_rng()
        self.level_seed = 0
        self.game = MarioGame(generate_level(0), 0)

    def reset(
        self, *, seed: int | None = None, rng: np.random.Generator | None = None
    ) -> tuple[State, dict[str, Any]]:
        """A new level and starting mode drawn from the generator."""
        if rng is not None:
            self.rng = rng
        elif seed is not None:
            self.rng = np.random.default_rng(seed)
        self.level_seed = int(self.rng.random() * N_LEVEL_SEEDS)
        mode = int(self.rng.random() * N_MODES)
        self.game = MarioGame(generate_level(self.level_seed), mode)
        return observe(self.game), self.info()

    def info(self) -> dict[str, Any]:
        """The episode's score and Mario's situation."""
        game = self.game
        return {
            "score": game.bonus,
            "mode": MODE_NAMES[game.mario.mode],
            "x": game.mario.x,
            "win": game.status == WON,
            "death": game.status == DEAD,
            "timeout": game.timed_out,
            "ticks": game.ticks,
            "level_seed": self.level_seed,
        }

    def step(self, action: int) -> tuple[State, float, bool, bool, dict[str, Any]]:
        """One tick with ``action`` in 0 .. 11."""
        action = check_action(action)
        if self.game.status != RUNNING:
            raise RuntimeError("the episode has ended: call reset()")
        reward = float(self.game.tick(action))
        terminated = self.game.status != RUNNING
        return observe(self.game), reward, terminated, False, self.info()

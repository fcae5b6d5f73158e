"""Gymnasium registration of the domains, when Gymnasium is installed.

``gymnasium.make("app.rl.gym_envs:sasslab/Soccer-v1")`` imports this module, which
registers the environments, then makes one. Observations are the domains' state tuples
as arrays; Pursuit takes one action per predator and observes both predators' states; Mario
observes the 10 integers of MARIO.md and draws each episode's level and mode from Gymnasium's
generator.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from app.rl.domains import mario, pursuit, soccer
from app.rl.domains.mario import observe as mario_observe

try:
    import gymnasium
    from gymnasium import spaces
except ImportError:  # the engine works without Gymnasium
    gymnasium = None  # type: ignore[assignment]


SOCCER_ID = "sasslab/Soccer-v1"
PURSUIT_ID = "sasslab/Pursuit-v1"
MARIO_ID = "sasslab/Mario-v1"

if gymnasium is not None:

    class EngineGym(gymnasium.Env):
        """One of the engine's environments with Gymnasium's seeding: ``game`` resets from
        Gymnasium's np_random, and observations are its state tuples as int64 arrays."""

        metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - Gymnasium's convention
        game: Any

        def reset(
            self, *, seed: int | None = None, options: dict[str, Any] | None = None
        ) -> tuple[np.ndarray, dict[str, Any]]:
            """Start an episode; the generator is Gymnasium's np_random."""
            super().reset(seed=seed)
            state, info = self.game.reset(rng=self.np_random)
            return np.array(state, dtype=np.int64), info

        def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
            """One step of the game with ``action``."""
            state, reward, terminated, truncated, info = self.game.step(self.game_action(action))
            return np.array(state, dtype=np.int64), reward, terminated, truncated, info

        def game_action(self, action: Any) -> Any:
            """Gymnasium's action as the game takes it: one int."""
            return int(action)

    class SoccerGym(EngineGym):
        """soccer.SoccerEnv; a step is one joint move."""

        def __init__(self, avoid_collisions: bool = False) -> None:
            self.game = soccer.SoccerEnv(avoid_collisions=avoid_collisions)
            self.observation_space = spaces.MultiDiscrete([8, 8, 8, 8, 2])
            self.action_space = spaces.Discrete(soccer.N_ACTIONS)

    class PursuitGym(EngineGym):
        """pursuit.PursuitEnv, both predators; a step is one iteration: prey, predator 1, 2."""

        def __init__(self) -> None:
            self.game = pursuit.PursuitEnv()
            self.observation_space = spaces.Box(-19, 19, shape=(2, 4), dtype=np.int64)
            self.action_space = spaces.MultiDiscrete([pursuit.N_ACTIONS, pursuit.N_ACTIONS])

        def game_action(self, action: Any) -> tuple[int, int]:
            """One action per predator."""
            a1, a2 = (int(a) for a in action)
            return a1, a2

    class MarioGym(EngineGym):
        """mario.MarioEnv; a step is one tick, each episode a level and mode drawn afresh."""

        def __init__(self) -> None:
            self.game = mario.MarioEnv()
            self.observation_space = spaces.MultiDiscrete(list(mario_observe.RANGES))
            self.action_space = spaces.Discrete(mario.N_ACTIONS)

    ENTRY_POINTS = {SOCCER_ID: "SoccerGym", PURSUIT_ID: "PursuitGym", MARIO_ID: "MarioGym"}

    def register() -> None:
        """Register every environment with Gymnasium (idempotent)."""
        for env_id, class_name in ENTRY_POINTS.items():
            if env_id not in gymnasium.registry:
                gymnasium.register(id=env_id, entry_point=f"{__name__}:{class_name}")

    register()

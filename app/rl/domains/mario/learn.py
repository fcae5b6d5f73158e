"""A Watkins Q(lambda) agent learning Mario in the compiled loop (kernel_learn).

The Q agent only, for now: the registry offers Mario's participant conditions once their
hooks meet the growing rows. The tables start small and grow as the agent visits new states;
``table_bytes`` says what they hold. ``mario_trainer`` is what the procedures train.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from app.rl.agents.config import MARIO_LEARNER, AgentSpec, LearnerConfig
from app.rl.agents.kernels import (
    CALLBACK_SLOTS,
    CONFIG_SLOTS,
    FAILED,
    GROW,
    PARAMETER_SLOTS,
    S_STEPS,
    STAT_SLOTS,
)
from app.rl.agents.state_index import StateIndex, grown_index, index_full, new_state_index, rows_used
from app.rl.agents.tables import MAX_TILES, RAW, WEIGHT_UPDATES, grown_learner, new_cache, new_learner
from app.rl.domains.mario.game import N_ACTIONS
from app.rl.domains.mario.kernel_learn import EPISODE_SLOTS, NEW_ROWS_PER_TICK, play
from app.rl.domains.mario.kernel_state import new_game

FIRST_ROWS = 1 << 14


class MarioAgent:
    """One Q(lambda) learner, its state index, and the game it is playing."""

    def __init__(self, config: LearnerConfig = MARIO_LEARNER, rng: np.random.Generator | None = None) -> None:
        self.config = config
        self.rng = rng if rng is not None else np.random.default_rng()
        self.index: StateIndex = new_state_index(2 * FIRST_ROWS)
        self.learner = new_learner(FIRST_ROWS, N_ACTIONS, config)
        self.cache = new_cache(1, RAW, False, False)
        self.cfg = CONFIG_SLOTS.pack(
            mode=RAW,
            uses_shaping=0,
            uses_similar=0,
            ties_random=config.ties_random,
            actions=N_ACTIONS,
            states=1,
            direct_shaping=0,
            direct_similar=0,
        )
        self.par = PARAMETER_SLOTS.pack(
            alpha=config.alpha,
            gamma=config.gamma,
            epsilon=config.epsilon,
            lam=config.lam,
            trace_cutoff=config.trace_cutoff,
        )
        self.cbs = CALLBACK_SLOTS.zeros()
        self.ep = EPISODE_SLOTS.zeros()
        self.game = new_game()
        self.stats = STAT_SLOTS.zeros()
        self.vals = np.zeros(N_ACTIONS)
        self.rows = np.zeros(MAX_TILES, dtype=np.int64)

    def play(self, n_games: int, learning: bool = True) -> np.ndarray:
        """Play ``n_games`` whole games (learning, or greedy); their scores."""
        scores = np.zeros(n_games, dtype=np.int64)
        done = 0
        while done < n_games:
            status, ended = play(
                n_games - done,
                learning,
                self.ep,
                self.game,
                self.learner,
                self.index,
                self.cache,
                self.cfg,
                self.par,
                self.cbs,
                self.rng,
                scores[done:],
                self.stats,
                self.vals,
                self.rows,
            )
            done += ended
            if status == GROW:
                self.grow()
            elif status == FAILED:  # no hooks yet, so nothing can fail: a bug if it does
                raise RuntimeError("the Mario loop failed without a participant function")
        return scores

    def grow(self) -> None:
        """Double the index or the weights, whichever lacks room for the next tick."""
        if index_full(self.index, NEW_ROWS_PER_TICK):
            self.index = grown_index(self.index)
        rows = self.learner.q.shape[0]
        if rows_used(self.index) + NEW_ROWS_PER_TICK > rows:
            self.learner = grown_learner(self.learner, 2 * rows, self.config)

    @property
    def states_visited(self) -> int:
        """Distinct states met so far (a row of weights each)."""
        return rows_used(self.index)

    @property
    def ticks(self) -> int:
        """Ticks played so far."""
        return int(self.stats[S_STEPS])

    @property
    def env_steps(self) -> int:
        """Ticks played so far (the procedures' name for them)."""
        return self.ticks

    @property
    def q_updates(self) -> int:
        """Weight updates so far."""
        return int(self.learner.counters[WEIGHT_UPDATES])

    def table_bytes(self) -> int:
        """Bytes of the weights, their trace positions and the state index."""
        parts = (self.learner.q, self.learner.tr_pos, self.index.keys, self.index.rows)
        return sum(part.nbytes for part in parts)


def mario_trainer(spec: AgentSpec, hooks: Any, rng: np.random.Generator) -> MarioAgent:
    """The agent a procedure trains for ``spec`` (the registry offers Mario's Q agent only)."""
    if spec.condition != "Q" or hooks is not None:
        raise ValueError(f"mario-v1 trains the Q agent only so far, not {spec.condition}")
    return MarioAgent(spec.learner, rng)

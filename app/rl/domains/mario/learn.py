"""A Watkins Q(lambda) agent learning Mario in the compiled loop (kernel_learn).

Q, QA, QR, QS and QRS: the participant's functions stay in Python and are asked about
states, which the bridge makes from the rows the loop works on (``row_domain``). QA's
weights have a row per abstract state; its map from visited rows grows with the weights.
The tables start small and grow as the agent visits new states; ``table_bytes`` says what
they hold. ``mario_trainer`` is what the procedures train.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, cast

import numpy as np

from app.rl.agents.config import MARIO_LEARNER, AgentSpec, LearnerConfig, MarioOptions
from app.rl.agents.kernels import (
    C_MODE,
    CALLBACK_SLOTS,
    CONFIG_SLOTS,
    FAILED,
    GROW,
    OK,
    PARAMETER_SLOTS,
    S_STEPS,
    STAT_SLOTS,
)
from app.rl.agents.state_index import (
    StateIndex,
    grown_index,
    index_full,
    key_of_row,
    new_state_index,
    row_for_key,
    rows_used,
)
from app.rl.agents.tables import (
    ABSTRACT,
    EMPTY,
    MAX_PAIRS,
    MAX_TILES,
    RAW,
    WEIGHT_UPDATES,
    grown,
    grown_learner,
    new_cache,
    new_learner,
    short_of_room,
)
from app.rl.domains.mario import observe
from app.rl.domains.mario.game import N_ACTIONS
from app.rl.domains.mario.kernel_learn import (
    EPISODE_SLOTS,
    NEW_ROWS_PER_TICK,
    OPTION_SLOTS,
    ROW_BOUND,
    play,
)
from app.rl.domains.mario.kernel_state import new_game
from app.rl.domains.mario.memo import RecordingHooks, memo_of_answers
from app.rl.engine import Bridge
from app.rl.hooks import HookError, Hooks
from app.rl.memo import Memo
from app.rl.native import FaultWatch

if TYPE_CHECKING:
    from app.rl.domains.registry import DomainSpec

FIRST_ROWS = 1 << 14


class MarioAgent:
    """One Q(lambda) learner, its state index, the game it is playing, and its hooks' bridge."""

    def __init__(
        self,
        config: LearnerConfig = MARIO_LEARNER,
        rng: np.random.Generator | None = None,
        spec: AgentSpec | None = None,
        hooks: Hooks | None = None,
        domain: DomainSpec | None = None,
    ) -> None:
        """``spec`` names the condition (Q without it); ``hooks`` and ``domain`` its functions."""
        self.config = config
        self.rng = rng if rng is not None else np.random.default_rng()
        features = (spec or AgentSpec("Q", config)).features
        mode = ABSTRACT if features.abstracts else RAW
        self.index: StateIndex = new_state_index(2 * FIRST_ROWS)
        self.learner = new_learner(FIRST_ROWS, N_ACTIONS, config)
        # QA's cache maps each visited row to its abstract row: as many entries as weight rows.
        rows_of = FIRST_ROWS if mode == ABSTRACT else 1
        self.cache = new_cache(rows_of, mode, shaping=features.uses_shaping, similar=features.uses_similar)
        self.cfg = CONFIG_SLOTS.pack(
            mode=mode,
            uses_shaping=features.uses_shaping,
            uses_similar=features.uses_similar,
            ties_random=config.ties_random,
            actions=N_ACTIONS,
            states=ROW_BOUND,
            direct_shaping=0,
            direct_similar=0,
        )
        self.reserve = NEW_ROWS_PER_TICK + (MAX_PAIRS if features.uses_similar else 0)
        self.par = PARAMETER_SLOTS.pack(
            alpha=config.alpha,
            gamma=config.gamma,
            epsilon=config.epsilon,
            lam=config.lam,
            trace_cutoff=config.trace_cutoff,
        )
        options = spec.options if spec is not None else MarioOptions()
        self.opts = OPTION_SLOTS.pack(
            similar_next_action=isinstance(options, MarioOptions) and options.similar_next_action
        )
        self.bridge = Bridge(hooks, row_domain(domain, self), self.cache) if domain else None
        self.cbs = self.bridge.addresses if self.bridge else CALLBACK_SLOTS.zeros()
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
            with FaultWatch():
                status, ended = self._kernel(n_games - done, learning, scores[done:])
            done += ended
            if status == GROW:
                self.grow()
            elif status == FAILED:
                raise self._failure()
            elif status != OK:
                raise RuntimeError(f"unexpected kernel status {status}")
        return scores

    def _kernel(self, n_games: int, learning: bool, scores: np.ndarray) -> tuple[int, int]:
        """One call of the compiled loop."""
        status, ended = play(
            n_games,
            learning,
            self.ep,
            self.game,
            self.learner,
            self.index,
            self.cache,
            self.cfg,
            self.par,
            self.opts,
            self.cbs,
            self.rng,
            scores,
            self.stats,
            self.vals,
            self.rows,
        )
        return int(status), int(ended)

    def _failure(self) -> HookError:
        """Why the loop stopped: the participant's error (the loop cannot fail without one)."""
        if self.bridge is None or self.bridge.hooks is None:
            return HookError(
                "internal", "internal error: the Mario loop failed without a participant function"
            )
        self.ep[:] = 0  # the game in progress is abandoned with the run
        return self.bridge.explain_fault(self.cache.fault)

    def grow(self) -> None:
        """Make room for the next tick: the index, the weights and the hook cache, as short."""
        while index_full(self.index, self.reserve):
            self.index = grown_index(self.index)
        rows = self.learner.q.shape[0]
        if rows_used(self.index) + self.reserve > rows:
            if rows >= ROW_BOUND:
                raise HookError("limit", f"the agent met more than {ROW_BOUND:,} states")
            self.learner = grown_learner(self.learner, 2 * rows, self.config)
        if self.cfg[C_MODE] == ABSTRACT and self.cache.row_of.size < self.learner.q.shape[0]:
            self.cache = self.cache._replace(row_of=grown_row_of(self.cache.row_of, self.learner.q.shape[0]))
        if any(short_of_room(self.cache, 1)):
            self.cache = grown(self.cache, 1)

    def state_of_row(self, row: int) -> observe.State:
        """The state a row stands for (what the participant's functions are asked about)."""
        return observe.decode(key_of_row(self.index, row))

    def row_of_state(self, state: tuple[int, ...]) -> int:
        """A state's row, given now if it is new (the loop reserved room for it)."""
        return int(row_for_key(self.index, observe.encode(cast(observe.State, state))))

    def memo(self, repetition: int) -> Memo:
        """Every answer of the participant's functions by state key (a recording run's)."""
        hooks = self.bridge.hooks if self.bridge else None
        if isinstance(hooks, RecordingHooks):
            return hooks.memo(repetition)
        return memo_of_answers(repetition, {}, {}, {})

    @property
    def abstracts(self) -> bool:
        """Whether the weights are kept per abstract state (QA)."""
        return bool(self.cfg[C_MODE] == ABSTRACT)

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
        parts = (self.learner.q, self.learner.tr_pos, self.index.keys, self.index.rows, self.index.row_keys)
        return sum(part.nbytes for part in parts)


def grown_row_of(row_of: np.ndarray, size: int) -> np.ndarray:
    """QA's visited-row -> abstract-row map with ``size`` entries, the new ones unknown."""
    bigger = np.full(size, EMPTY, dtype=np.int64)
    bigger[: row_of.size] = row_of
    return bigger


def row_domain(domain: DomainSpec, agent: MarioAgent) -> DomainSpec:
    """The domain as the hooks' bridge sees it: a state number is a row of the agent's index."""
    return replace(domain, encode=agent.row_of_state, decode=agent.state_of_row)


def mario_trainer(
    domain: DomainSpec, spec: AgentSpec, hooks: Hooks | None, rng: np.random.Generator, memoise: bool = False
) -> MarioAgent:
    """The agent a procedure trains for ``spec``; ``memoise`` records its functions' answers."""
    if spec.tile_coding:
        raise ValueError("mario-v1 has no tile coding")
    # The recorder stands in for the participant's Hooks, answering as they do.
    recorded = cast(Hooks, RecordingHooks(hooks)) if memoise and hooks is not None else hooks
    return MarioAgent(spec.learner, rng, spec, recorded, domain)

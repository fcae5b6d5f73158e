"""Frozen configurations of the learners and of each domain's study options."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any


@dataclass(frozen=True, kw_only=True)
class AgentFeatures:
    """What an agent adds to tabular Q-learning, each through one of the participant's functions."""

    abstracts: bool = False
    """Learns over the participant's state abstraction: ``abstract(state)``, or ``tiles(state)``
    with tile coding (QA)."""
    uses_shaping: bool = False
    """Adds the participant's ``shaping(state, action, next_state)`` to every training reward
    (QR, QRS)."""
    uses_similar: bool = False
    """Spreads every update to the participant's ``similar(state, action)`` pairs (QS, QRS)."""

    @property
    def needs_source(self) -> bool:
        """Whether the agent runs participant code (every condition but the baseline Q)."""
        return self.abstracts or self.uses_shaping or self.uses_similar

    def hooks(self, tile_coding: bool = False) -> tuple[str, ...]:
        """The participant's functions the agent calls."""
        abstraction = "tiles" if tile_coding else "abstract"
        named = (
            (abstraction, self.abstracts),
            ("shaping", self.uses_shaping),
            ("similar", self.uses_similar),
        )
        return tuple(name for name, used in named if used)


FEATURES_OF_CONDITION = {
    "Q": AgentFeatures(),
    "QA": AgentFeatures(abstracts=True),
    "QR": AgentFeatures(uses_shaping=True),
    "QS": AgentFeatures(uses_similar=True),
    "QRS": AgentFeatures(uses_shaping=True, uses_similar=True),
}
"""The study's conditions: the one place their letters are read."""
CONDITIONS = tuple(FEATURES_OF_CONDITION)
HOOKS_OF_CONDITION = {condition: features.hooks() for condition, features in FEATURES_OF_CONDITION.items()}


def features_of(condition: str) -> AgentFeatures:
    """The features of a condition (Q, QA, QR, QS, QRS); ValueError if unknown."""
    if condition not in FEATURES_OF_CONDITION:
        raise ValueError(f"unknown condition {condition!r}; expected one of {list(CONDITIONS)}")
    return FEATURES_OF_CONDITION[condition]


@dataclass(frozen=True)
class LearnerConfig:
    """Tabular Q-learning, or Watkins Q(lambda) with replacing traces when lam > 0."""

    alpha: float
    """Step size; with tile coding it applies to each active weight."""
    gamma: float
    """Discount factor."""
    epsilon: float
    """Exploration probability during training (tests are greedy)."""
    lam: float = 0.0
    """Trace decay lambda; 0 is one-step Q-learning (and QS-learning)."""
    trace_cutoff: float = 0.001
    """Traces below this are dropped."""
    ties_random: bool = False
    """Break argmax ties at random (else the first maximal action)."""
    q_init: float = 0.0
    """Initial Q value."""

    def with_(self, **changes: Any) -> LearnerConfig:
        """A copy with some fields changed."""
        return replace(self, **changes)


@dataclass(frozen=True)
class SoccerOptions:
    """Soccer's study options; the named differences from the study's code default off."""

    builtin_shaping: bool = True
    """Experiment 1's potential-based shaping, given to every agent (the baseline too)."""
    opponent_avoids_collisions: bool = False
    """The paper's footnote: the attacking opponent turns aside rather than bump."""
    random_goal_potential: bool = False
    """Study code: the attacking potential picks a goal row at random on every call."""
    bootstrap_after_goal: bool = False
    """Study code: the update after a goal bootstraps from the post-goal state."""
    short_batches: bool = False
    """Study code: each batch of N games played only N - 1 (a loop off by one)."""


@dataclass(frozen=True)
class PursuitOptions:
    """Pursuit's study options; the named differences from the study's code default off."""

    double_update_after_capture: bool = False
    """Study code: when predator 1 captures, predator 2's update is applied twice."""
    study_timing: bool = False
    """Study code: each predator moves with the action it chose right after its own previous
    move, and learns from the state just before its move to the state just after it
    (STUDY.md section 7); off, both choose from the iteration's start and learn over it."""


@dataclass(frozen=True)
class MarioOptions:
    """Mario's study options; the named differences from the study's code default off."""

    similar_next_action: bool = False
    """Study code: QS(lambda) gave each similar pair the next action instead of its own
    (STUDY.md section 7), choosing that action before the update."""


@dataclass(frozen=True)
class AgentSpec:
    """What a run trains: a condition, its learner, and the domain's options."""

    condition: str
    learner: LearnerConfig
    options: SoccerOptions | PursuitOptions | MarioOptions = field(default_factory=SoccerOptions)
    tile_coding: bool = False
    """QA with ``tiles(state)`` (Q is the sum of the active tiles' weights)."""

    @property
    def features(self) -> AgentFeatures:
        """What the condition adds to Q-learning (not logged: the condition says it)."""
        return features_of(self.condition)

    def as_dict(self) -> dict[str, Any]:
        """Plain data, logged with every run."""
        return asdict(self)


SOCCER_LEARNER = LearnerConfig(alpha=0.1, gamma=0.9, epsilon=0.05, ties_random=False)
PURSUIT_LEARNER = LearnerConfig(alpha=0.1 / 32, gamma=0.9, epsilon=0.1, ties_random=True)
PURSUIT_TILES_LEARNER = PURSUIT_LEARNER.with_(lam=0.9, trace_cutoff=1e-9)
PURSUIT_PAPER_LAMBDA = PURSUIT_LEARNER.with_(lam=0.9, trace_cutoff=1e-9)
MARIO_LEARNER = LearnerConfig(
    alpha=0.01, gamma=0.9, epsilon=0.05, lam=0.5, trace_cutoff=0.001, ties_random=True
)
"""Watkins Q(lambda) as the study's Mario agents learned (MARIO.md)."""

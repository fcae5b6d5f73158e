"""Frozen configurations of the learners and of each domain's study options."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

CONDITIONS = ("Q", "QA", "QR", "QS", "QRS")
HOOKS_OF_CONDITION: dict[str, tuple[str, ...]] = {
    "Q": (),
    "QA": ("abstract",),
    "QR": ("shaping",),
    "QS": ("similar",),
    "QRS": ("shaping", "similar"),
}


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


@dataclass(frozen=True)
class AgentSpec:
    """What a run trains: a condition, its learner, and the domain's options."""

    condition: str
    learner: LearnerConfig
    options: SoccerOptions | PursuitOptions = field(default_factory=SoccerOptions)
    tile_coding: bool = False
    """QA with ``tiles(state)`` (Q is the sum of the active tiles' weights)."""

    def as_dict(self) -> dict[str, Any]:
        """Plain data, logged with every run."""
        return asdict(self)


SOCCER_LEARNER = LearnerConfig(alpha=0.1, gamma=0.9, epsilon=0.05, ties_random=False)
PURSUIT_LEARNER = LearnerConfig(alpha=0.1 / 32, gamma=0.9, epsilon=0.1, ties_random=True)
PURSUIT_TILES_LEARNER = PURSUIT_LEARNER.with_(lam=0.9, trace_cutoff=1e-9)
PURSUIT_PAPER_LAMBDA = PURSUIT_LEARNER.with_(lam=0.9, trace_cutoff=1e-9)

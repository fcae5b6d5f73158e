"""Versioned domain ids and everything the engine needs to know of each domain."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.rl.agents.config import (
    MARIO_LEARNER,
    PURSUIT_LEARNER,
    SOCCER_LEARNER,
    LearnerConfig,
    MarioOptions,
    PursuitOptions,
    SoccerOptions,
)
from app.rl.agents.slots import Slots
from app.rl.domains import pursuit, pursuit_kernel, soccer, soccer_kernel
from app.rl.domains.mario import game as mario_game
from app.rl.domains.mario import kernel_learn as mario_kernel
from app.rl.domains.mario import observe as mario_observe
from app.rl.hooks import DomainRules
from app.rl.procedure import Procedure


@dataclass(frozen=True)
class DomainSpec:
    """A domain: encodings, compiled loop, defaults and procedures."""

    id: str
    name: str
    n_states: int
    n_actions: int
    learners: int
    encode: Callable[[Any], int]
    decode: Callable[[int], tuple[int, ...]]
    is_state: Callable[[object], bool]
    state_doc: str
    lower_is_better: bool
    score_name: str
    learner: LearnerConfig
    options_type: type
    play: Callable[..., tuple[int, int]]
    episode_slots: Slots
    score: Callable[[np.ndarray], float]
    options_array: Callable[[Any], np.ndarray]
    procedures: dict[str, Procedure] = field(default_factory=dict)
    trainer: Callable[..., Any] | None = None
    """Makes the agent a procedure trains, from (domain, spec, hooks, rng, memoise); None: the
    engine's Trainer over a dense table of ``n_states`` rows."""
    replay: Callable[[Any, np.random.Generator], dict[str, Any]] | None = None
    """Records one greedy game of the domain's own agent (the replay's plain data); None:
    ``app.rl.replay`` plays the engine Trainer's."""
    tile_coding: bool = True
    """Whether QA may be written as tiles(state)."""

    @property
    def rules(self) -> DomainRules:
        """What the hook checks need."""
        return DomainRules(self.name, self.n_actions, self.is_state, self.state_doc)

    def default_options(self) -> SoccerOptions | PursuitOptions | MarioOptions:
        """The domain's default study options."""
        return self.options_type()


def winning_ratio(results: np.ndarray) -> float:
    """Learner wins / decided games (draws excluded); 0 when no game was decided."""
    wins = int(np.count_nonzero(results > 0))
    losses = int(np.count_nonzero(results < 0))
    return wins / (wins + losses) if wins + losses else 0.0


def mean_steps(results: np.ndarray) -> float:
    """Mean iterations to capture (capped games count their cap)."""
    return float(results.mean()) if results.size else float("nan")


def soccer_options(options: SoccerOptions) -> np.ndarray:
    """The compiled loop's option flags (``short_batches`` is the batches' size, not the loop's)."""
    return soccer_kernel.OPTION_SLOTS.pack(
        builtin_shaping=options.builtin_shaping,
        opponent_avoids_collisions=options.opponent_avoids_collisions,
        random_goal_potential=options.random_goal_potential,
        bootstrap_after_goal=options.bootstrap_after_goal,
    )


def mario_trainer(
    domain: DomainSpec, spec: Any, hooks: Any, rng: np.random.Generator, memoise: bool = False
) -> Any:
    """Mario's own agent (imported here, not above: it bridges hooks through the engine,
    which imports this registry)."""
    from app.rl.domains.mario.learn import mario_trainer as make

    return make(domain, spec, hooks, rng, memoise)


def mario_replay(agent: Any, rng: np.random.Generator) -> dict[str, Any]:
    """A greedy game of Mario's agent (imported here for the same reason as its trainer)."""
    from app.rl.domains.mario.replay import mario_replay as record

    return record(agent, rng)


def mean_score(results: np.ndarray) -> float:
    """Mean final bonus points of the games."""
    return float(results.mean()) if results.size else float("nan")


def mario_options(options: MarioOptions) -> np.ndarray:
    """The compiled loop's option flags."""
    return mario_kernel.OPTION_SLOTS.pack(similar_next_action=options.similar_next_action)


def pursuit_options(options: PursuitOptions) -> np.ndarray:
    """The compiled loop's option flags."""
    return pursuit_kernel.OPTION_SLOTS.pack(
        double_update_after_capture=options.double_update_after_capture,
        study_timing=options.study_timing,
    )


SOCCER = DomainSpec(
    id="soccer-v1",
    name="soccer",
    n_states=soccer.N_STATES,
    n_actions=soccer.N_ACTIONS,
    learners=1,
    encode=soccer.encode,
    decode=soccer.decode,
    is_state=soccer.is_state,
    state_doc="(me_x, me_y, opp_x, opp_y, i_have_ball) with x, y in 0-7 and the ball 0 or 1",
    lower_is_better=False,
    score_name="winning ratio",
    learner=SOCCER_LEARNER,
    options_type=SoccerOptions,
    play=soccer_kernel.play,
    episode_slots=soccer_kernel.EPISODE_SLOTS,
    score=winning_ratio,
    options_array=soccer_options,
    procedures={
        "test": Procedure(
            name="test",
            train_games=1000,
            batch_games=50,
            test_games=10_000,
            repetitions=1,
            description="Participant test: 1,000 training games, 10,000 greedy test games after every 50",
        ),
        "evaluate": Procedure(
            name="evaluate",
            train_games=1000,
            batch_games=50,
            test_games=10_000,
            repetitions=50,
            description="Experiment 1 evaluation: the test procedure, 50 repetitions",
        ),
        "evaluate-exp3": Procedure(
            name="evaluate-exp3",
            train_games=2000,
            batch_games=50,
            test_games=10_000,
            repetitions=350,
            description="Experiment 3 evaluation: 2,000 games, tests every 50, 350 repetitions",
        ),
    },
)

PURSUIT = DomainSpec(
    id="pursuit-v1",
    name="pursuit",
    n_states=pursuit.N_STATES,
    n_actions=pursuit.N_ACTIONS,
    learners=2,
    encode=pursuit.encode,
    decode=pursuit.decode,
    is_state=pursuit.is_state,
    state_doc="(x_self - x_other, y_self - y_other, x_self - x_prey, y_self - y_prey), each in -19..19",
    lower_is_better=True,
    score_name="steps to capture",
    learner=PURSUIT_LEARNER,
    options_type=PursuitOptions,
    play=pursuit_kernel.play,
    episode_slots=pursuit_kernel.EPISODE_SLOTS,
    score=mean_steps,
    options_array=pursuit_options,
    procedures={
        "test": Procedure(
            name="test",
            train_games=100_000,
            batch_games=100,
            test_games=0,
            repetitions=1,
            description="Participant test: 100,000 training games, the mean steps of each 100-game batch",
        ),
        "evaluate": Procedure(
            name="evaluate",
            train_games=200_000,
            batch_games=10_000,
            test_games=10_000,
            repetitions=50,
            description=(
                "Evaluation: 200,000 training games, 10,000 greedy test games every 10,000, 50 repetitions"
            ),
        ),
        "evaluate-exp3": Procedure(
            name="evaluate-exp3",
            train_games=10_000,
            batch_games=100,
            test_games=10_000,
            repetitions=50,
            description="Experiment 3 evaluation: 10,000 games, 10,000 test games every 100, 50 repetitions",
        ),
    },
)

MARIO_EVALUATION = dict(train_games=200_000, batch_games=10_000, test_games=1000, repetitions=50)
"""MARIO.md's final evaluation (Experiment 3; the study's code ran 10 repetitions)."""

MARIO = DomainSpec(
    id="mario-v1",
    name="mario",
    n_states=mario_observe.N_STATES,
    n_actions=mario_game.N_ACTIONS,
    learners=1,
    encode=mario_observe.encode,
    decode=mario_observe.decode,
    is_state=mario_observe.is_state,
    state_doc=(
        "(can_jump, on_ground, able_to_shoot, direction, close_enemies, mid_enemies, far_enemies, "
        "obstacles, enemy_dx, enemy_dy): 0/1, 0/1, 0/1, 0-8, 0-255, 0-255, 0, 0-15, 0-21, 0-21"
    ),
    lower_is_better=False,
    score_name="bonus points",
    learner=MARIO_LEARNER,
    options_type=MarioOptions,
    play=mario_kernel.play,
    episode_slots=mario_kernel.EPISODE_SLOTS,
    score=mean_score,
    options_array=mario_options,
    procedures={
        "test": Procedure(
            name="test",
            train_games=7500,
            batch_games=100,
            test_games=0,
            repetitions=1,
            description="Participant test: 7,500 training games, the mean score of each 100-game batch",
        ),
        "evaluate": Procedure(
            name="evaluate",
            **MARIO_EVALUATION,
            description=(
                "Final evaluation: 200,000 training games, 1,000 greedy test games every 10,000, "
                "50 repetitions"
            ),
        ),
        "evaluate-exp3": Procedure(
            name="evaluate-exp3",
            **MARIO_EVALUATION,
            description="Experiment 3 evaluation: the final evaluation (the two are the same for Mario)",
        ),
    },
    trainer=mario_trainer,
    tile_coding=False,
    replay=mario_replay,
)

DOMAINS = {spec.id: spec for spec in (SOCCER, PURSUIT, MARIO)}
ALIASES = {"soccer": "soccer-v1", "pursuit": "pursuit-v1", "mario": "mario-v1"}


def get_domain(name: str) -> DomainSpec:
    """A domain by versioned id or short name."""
    key = ALIASES.get(name, name)
    if key not in DOMAINS:
        known = ", ".join(sorted([*DOMAINS, *ALIASES]))
        raise KeyError(f"unknown domain {name!r}; known: {known}")
    return DOMAINS[key]

"""Pursuit's study_timing option: a plain-Python learner over PursuitEnv against the kernel.

The reference loop below plays the study's decision timing move by move (STUDY.md section 7)
with its own tables and the same generator, drawing the same numbers in the same order:
per episode, predator 1's then predator 2's first choice; per iteration, the prey's draws,
then for each predator in turn its update and right away its next choice (epsilon draw, then
the random action or the tie draw). The kernel must reproduce its tables exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from app.rl.agents.config import PURSUIT_LEARNER, AgentSpec, LearnerConfig, PursuitOptions
from app.rl.agents.kernels import P_EPSILON
from app.rl.domains import pursuit
from app.rl.domains import pursuit_kernel as pk
from app.rl.domains.registry import PURSUIT
from app.rl.engine import Trainer
from app.rl.hooks import load_hooks, pair_keys
from tests.fixtures.choices import choose

REFERENCE = Path(__file__).resolve().parents[2] / "study_assets" / "reference" / "pursuit"
N = pursuit.N_ACTIONS
ALPHA, GAMMA = PURSUIT_LEARNER.alpha, PURSUIT_LEARNER.gamma


@dataclass
class PyLearner:
    """One predator's table, shaping, similar pairs and Watkins traces, as dictionaries."""

    config: LearnerConfig
    shaping: Callable[..., float] | None = None
    similar: Callable[..., list] | None = None
    q: dict[tuple[int, int], float] = field(default_factory=dict)
    traces: dict[tuple[int, int], float] = field(default_factory=dict)

    def values(self, s: int) -> list[float]:
        return [self.q.get((s, a), 0.0) for a in range(N)]

    def pairs(self, s: int, a: int) -> list[tuple[tuple[int, int], float]]:
        if self.similar is None:
            return []
        keys = pair_keys(self.similar(pursuit.decode(s), a), pursuit.encode, N, s * N + a)
        return [((key // N, key % N), sigma) for key, sigma in keys.items()]

    def update(self, s: int, a: int, reward: float, s2: int, terminal: bool) -> None:
        """td_update: delta once, then the pair itself and its similar pairs (or their traces)."""
        if self.shaping is not None:
            reward = reward + self.shaping(pursuit.decode(s), a, pursuit.decode(s2))
        target = reward if terminal else reward + self.config.gamma * max(self.values(s2))
        delta = target - self.q.get((s, a), 0.0)
        alpha = self.config.alpha
        if self.config.lam > 0.0:
            for pair, sigma in [((s, a), 1.0), *self.pairs(s, a)]:
                self.traces[pair] = max(self.traces.get(pair, 0.0), sigma)
            step = alpha * delta
            for pair, e in self.traces.items():
                self.q[pair] = self.q.get(pair, 0.0) + step * e
            return
        self.q[(s, a)] = self.q.get((s, a), 0.0) + alpha * delta
        for pair, sigma in self.pairs(s, a):
            self.q[pair] = self.q.get(pair, 0.0) + alpha * sigma * delta

    def after_choice(self, greedy: bool) -> None:
        """Watkins: decay the traces after a greedy choice, cut them after an exploratory one."""
        if self.config.lam <= 0.0:
            return
        factor = self.config.gamma * self.config.lam if greedy else 0.0
        decayed = {pair: e * factor for pair, e in self.traces.items()}
        self.traces = {p: e for p, e in decayed.items() if e >= self.config.trace_cutoff and factor > 0.0}


def study_game(
    env: pursuit.PursuitEnv,
    learners: list[PyLearner],
    rng: np.random.Generator,
    learning: bool,
    double_update: bool = False,
) -> int:
    """One episode with the study's timing; its iterations."""
    epsilon = learners[0].config.epsilon if learning else 0.0
    env.reset(rng=rng)
    pending = [
        choose(learners[i].values(pursuit.encode(env.observation(i))), epsilon, rng)[0] for i in (0, 1)
    ]
    while True:
        env.move_prey()
        for i in (0, 1):
            me, partner = learners[i], learners[1 - i]
            s = pursuit.encode(env.observation(i))
            caught = env.move_predator(i, pending[i])
            s2 = pursuit.encode(env.observation(i))
            if learning:
                me.update(s, pending[i], 1.0 if caught else 0.0, s2, caught)
            if caught:
                if learning:
                    waiting = pursuit.encode(env.observation(1 - i))
                    for _ in range(2 if i == 0 and double_update else 1):
                        partner.update(waiting, pending[1 - i], 1.0, waiting, True)
                return end_game(env, learners)
            pending[i], greedy = choose(me.values(s2), epsilon, rng)
            if learning:
                me.after_choice(greedy)
        if env.out_of_time:
            return end_game(env, learners)


def end_game(env: pursuit.PursuitEnv, learners: list[PyLearner]) -> int:
    for learner in learners:
        learner.traces = {}
    return env.iterations


def assert_same_table(kernel_q: np.ndarray, learner: PyLearner) -> None:
    """Every weight the kernel holds equals the reference's, bit for bit."""
    flat = kernel_q.reshape(-1)
    touched = {s * N + a for (s, a), v in learner.q.items() if v != 0.0}
    assert set(np.flatnonzero(flat).tolist()) == touched
    for key in touched:
        assert flat[key] == learner.q[(key // N, key % N)], (key // N, key % N)


def source(name: str) -> str:
    return (REFERENCE / name).read_text()


def namespace(text: str) -> dict:
    scope: dict = {}
    exec(compile(text, "agent.py", "exec"), scope)
    return scope


AGENTS = {
    "Q": ("Q", None, PURSUIT_LEARNER, False, 40),
    "Q double update": ("Q", None, PURSUIT_LEARNER, True, 40),
    "QR toward the prey": ("QR", "qr_toward_prey.py", PURSUIT_LEARNER, False, 40),
    "QS symmetry": ("QS", "qs_symmetry.py", PURSUIT_LEARNER, False, 12),
    "Q(0.9)": ("Q", None, PURSUIT_LEARNER.with_(lam=0.9, trace_cutoff=0.001), False, 12),
}


@pytest.mark.parametrize("name", list(AGENTS))
def test_the_kernel_reproduces_a_plain_python_learner(name: str) -> None:
    condition, filename, config, double_update, games = AGENTS[name]
    options = PursuitOptions(study_timing=True, double_update_after_capture=double_update)
    text = source(filename) if filename else None
    hooks = load_hooks(text, condition, PURSUIT.rules) if text else None
    trainer = Trainer(PURSUIT, AgentSpec(condition, config, options), hooks, np.random.default_rng(5))
    scope = namespace(text) if text else {}
    learners = [PyLearner(config, scope.get("shaping"), scope.get("similar")) for _ in range(2)]
    env, rng = pursuit.PursuitEnv(), np.random.default_rng(5)

    kernel_results = trainer.play(games, learning=True).tolist()
    python_results = [study_game(env, learners, rng, True, double_update) for _ in range(games)]
    assert kernel_results == python_results
    for kernel_learner, learner in zip(trainer.learners, learners, strict=True):
        assert_same_table(kernel_learner.q, learner)
    # Greedy test games with the learned tables go on identically, and so do the draws.
    assert trainer.play(5, learning=False).tolist() == [
        study_game(env, learners, rng, False) for _ in range(5)
    ]
    assert trainer.rng.random() == rng.random()


def test_the_reference_runs_meet_captures_by_both_and_the_cap() -> None:
    # The drive above covers every ending: predator 1's capture, predator 2's, and the cap.
    learners = [PyLearner(PURSUIT_LEARNER) for _ in range(2)]
    env, rng = pursuit.PursuitEnv(), np.random.default_rng(5)
    endings = {"1": 0, "2": 0, "cap": 0}
    for _ in range(40):
        iterations = study_game(env, learners, rng, True)
        if iterations >= pursuit.MAX_ITERATIONS:
            endings["cap"] += 1
        else:
            endings["1" if env.predators[0] == env.prey else "2"] += 1
    assert all(count > 0 for count in endings.values()), endings


# --- the rules on hand-built positions --------------------------------------------------

CORNER = ((0, 0), (1, 0), (0, 1))
"""The prey in the corner, predator 1 right of it, predator 2 below: the prey cannot move."""


def timed_trainer(double_update: bool = False) -> Trainer:
    """A Q agent with the study's timing that never explores."""
    options = PursuitOptions(study_timing=True, double_update_after_capture=double_update)
    trainer = Trainer(PURSUIT, AgentSpec("Q", PURSUIT_LEARNER, options), None, np.random.default_rng(0))
    trainer.par[P_EPSILON] = 0.0
    return trainer


def place(trainer: Trainer, cells: tuple[pursuit.Cell, ...], a1: int, a2: int) -> None:
    """A game in progress at ``cells`` (prey, predator 1, predator 2) with pending actions."""
    ep = trainer.ep
    ep[pk.PREY_X : pk.P2_Y + 1] = [v for cell in cells for v in cell]
    ep[pk.ITERATION], ep[pk.ACTION_1], ep[pk.ACTION_2], ep[pk.IN_GAME] = 0, a1, a2, 1


def play_on(trainer: Trainer) -> list[int]:
    """Play the placed game to its end (not from a fresh one, as Trainer.play would)."""
    results = np.zeros(1, dtype=np.int64)
    assert trainer._kernel(1, True, results) == (pk.OK, 1)
    return results.tolist()


def state(me: pursuit.Cell, other: pursuit.Cell, prey: pursuit.Cell) -> int:
    return pursuit.encode(pursuit.observe(me, other, prey))


def weights(trainer: Trainer, predator: int) -> dict[tuple[int, int], float]:
    q = trainer.learners[predator].q.reshape(-1)
    return {(int(k) // N, int(k) % N): float(q[k]) for k in np.flatnonzero(q)}


@pytest.mark.parametrize("double_update", [False, True])
def test_predator_1_captures_and_predator_2_learns_its_pending_action(double_update: bool) -> None:
    trainer = timed_trainer(double_update)
    prey, p1, p2 = CORNER
    place(trainer, CORNER, pursuit.LEFT, pursuit.RIGHT)
    assert play_on(trainer) == [1]
    # Predator 1: the state before its move, terminal (no bootstrap).
    assert weights(trainer, 0) == {(state(p1, p2, prey), pursuit.LEFT): ALPHA}
    # Predator 2: its pending action, from the state it sees after predator 1's capture.
    once = ALPHA * 1.0
    expected = once + ALPHA * (1.0 - once) if double_update else once
    assert weights(trainer, 1) == {(state(p2, prey, prey), pursuit.RIGHT): expected}


def test_predator_2_moves_from_the_position_after_predator_1s_move() -> None:
    trainer = timed_trainer()
    prey, p1, p2 = CORNER
    moved_p1 = (2, 0)
    q1 = trainer.learners[0].q
    q1[state(moved_p1, p2, prey), pursuit.STAY] = 0.5  # predator 1's next choice: STAY
    place(trainer, CORNER, pursuit.RIGHT, pursuit.UP)
    assert play_on(trainer) == [1]  # predator 2 catches the prey in the first iteration
    w1, w2 = weights(trainer, 0), weights(trainer, 1)
    # Predator 1 learned over its own move, bootstrapping from the state right after it.
    assert w1[(state(p1, p2, prey), pursuit.RIGHT)] == ALPHA * (GAMMA * 0.5)
    # Its pending STAY, chosen after its move, gets the capture's +1 from the final state.
    after = state(moved_p1, prey, prey)
    assert w1[(after, pursuit.STAY)] == ALPHA * 1.0
    assert len(w1) == 3  # those two and the preset weight
    # Predator 2's update is written to the state it saw just before moving: predator 1 moved.
    assert w2 == {(state(p2, moved_p1, prey), pursuit.UP): ALPHA}


def test_pending_actions_carry_over_to_the_next_iteration() -> None:
    trainer = timed_trainer()
    prey, p1, p2 = CORNER
    q1, q2 = trainer.learners[0].q, trainer.learners[1].q
    # Iteration 1: both STAY (the prey cannot move). Predator 1 then chooses LEFT where it
    # stands and predator 2 STAY; in iteration 2 predator 1's LEFT catches the prey.
    s1, s2 = state(p1, p2, prey), state(p2, p1, prey)
    q1[s1, pursuit.LEFT] = 0.5
    q2[s2, pursuit.STAY] = 0.5
    place(trainer, CORNER, pursuit.STAY, pursuit.STAY)
    assert play_on(trainer) == [2]
    assert weights(trainer, 0) == {
        (s1, pursuit.STAY): ALPHA * (GAMMA * 0.5),
        (s1, pursuit.LEFT): 0.5 + ALPHA * (1.0 - 0.5),
    }
    # Predator 2: STAY learned over its own move, then the capture's +1 for its
    # pending STAY from the position after predator 1's capture.
    assert weights(trainer, 1) == {
        (s2, pursuit.STAY): 0.5 + ALPHA * (GAMMA * 0.5 - 0.5),
        (state(p2, prey, prey), pursuit.STAY): ALPHA * 1.0,
    }

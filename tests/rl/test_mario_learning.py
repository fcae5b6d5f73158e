"""Mario's compiled Q(lambda) agent: the same games and weights as a plain-Python learner on
MarioEnv, the same again when its tables start tiny and grow, and learning that pays."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from app.rl.agents.config import MARIO_LEARNER, LearnerConfig
from app.rl.agents.state_index import row_of_key
from app.rl.agents.tables import LIVE_TRACES
from app.rl.domains.mario import MarioEnv
from app.rl.domains.mario import learn as mario_learn
from app.rl.domains.mario.game import N_ACTIONS
from app.rl.domains.mario.learn import MarioAgent
from app.rl.domains.mario.observe import encode
from tests.fixtures.choices import choose


@dataclass
class PlainWatkins:
    """Watkins Q(lambda) with replacing traces, on dictionaries keyed by (state key, action)."""

    config: LearnerConfig
    q: dict[tuple[int, int], float] = field(default_factory=dict)
    traces: dict[tuple[int, int], float] = field(default_factory=dict)

    def values(self, s: int) -> list[float]:
        return [self.q.get((s, a), 0.0) for a in range(N_ACTIONS)]

    def update(self, s: int, a: int, reward: float, s2: int, terminal: bool) -> None:
        target = reward if terminal else reward + self.config.gamma * max(self.values(s2))
        delta = target - self.q.get((s, a), 0.0)
        self.traces[(s, a)] = 1.0
        step = self.config.alpha * delta
        for pair, e in self.traces.items():
            self.q[pair] = self.q.get(pair, 0.0) + step * e

    def after_choice(self, greedy: bool) -> None:
        factor = self.config.gamma * self.config.lam if greedy else 0.0
        decayed = {pair: e * factor for pair, e in self.traces.items()}
        self.traces = {p: e for p, e in decayed.items() if e >= self.config.trace_cutoff and factor > 0.0}


def plain_games(n_games: int, seed: int) -> tuple[list[int], PlainWatkins]:
    """``n_games`` learning games of the plain learner on MarioEnv; their scores."""
    rng, env, learner = np.random.default_rng(seed), MarioEnv(), PlainWatkins(MARIO_LEARNER)
    epsilon, scores = MARIO_LEARNER.epsilon, []
    for _ in range(n_games):
        state, _ = env.reset(rng=rng)
        s = encode(state)
        a, _ = choose(learner.values(s), epsilon, rng)
        while True:
            state, reward, terminated, _, info = env.step(a)
            s2 = encode(state)
            learner.update(s, a, reward, s2, terminated)
            if terminated:
                scores.append(info["score"])
                learner.traces = {}
                break
            a, greedy = choose(learner.values(s2), epsilon, rng)
            learner.after_choice(greedy)
            s = s2
    return scores, learner


def assert_same_weights(agent: MarioAgent, plain: PlainWatkins) -> None:
    """Every weight of the plain learner, bit for bit, at its state's row in the agent."""
    keys = {s for s, _ in plain.q}
    assert agent.states_visited >= len(keys)
    for (s, a), value in plain.q.items():
        row = row_of_key(agent.index, s)
        assert row >= 0, s
        assert agent.learner.q[row, a] == value, (s, a)


def test_the_compiled_agent_plays_and_learns_as_the_plain_learner():
    scores, plain = plain_games(3, seed=5)
    agent = MarioAgent(rng=np.random.default_rng(5))
    assert agent.play(3).tolist() == scores
    assert_same_weights(agent, plain)
    assert agent.learner.counters[LIVE_TRACES] == 0  # the traces were dropped at the game's end


def test_tables_that_start_tiny_grow_without_changing_anything(monkeypatch):
    roomy = MarioAgent(rng=np.random.default_rng(2))
    expected = roomy.play(6)
    monkeypatch.setattr(mario_learn, "FIRST_ROWS", 4)
    tiny = MarioAgent(rng=np.random.default_rng(2))
    assert tiny.learner.q.shape[0] == 4
    assert tiny.play(6).tolist() == expected.tolist()
    assert tiny.states_visited == roomy.states_visited > 100  # many growths, each resumed
    rows = tiny.states_visited
    assert np.array_equal(tiny.learner.q[:rows], roomy.learner.q[:rows])
    assert np.array_equal(tiny.index.rows >= 0, tiny.index.keys >= 0)


def test_greedy_games_leave_the_weights_alone():
    agent = MarioAgent(rng=np.random.default_rng(1))
    agent.play(20)
    visited, before = agent.states_visited, agent.learner.q.copy()
    agent.play(5, learning=False)
    assert np.array_equal(agent.learner.q[:visited], before[:visited])
    assert not agent.learner.q[visited : agent.states_visited].any()  # new states: still 0


@pytest.mark.parametrize("seed", range(5))
def test_the_q_agent_improves_over_the_participant_test(seed):
    """MARIO.md's participant test: 7,500 games, 75 batch means; the last ten clearly higher."""
    scores = MarioAgent(rng=np.random.default_rng(seed)).play(7_500)
    batches = scores.reshape(75, 100).mean(axis=1)
    first, last = batches[:10].mean(), batches[-10:].mean()
    assert last > first + 200, (first, last)

"""Mario's compiled Q(lambda) agent: the same games and weights as a plain-Python learner on
MarioEnv, the same again when its tables start tiny and grow, and learning that pays."""

from __future__ import annotations

import numpy as np
import pytest

from app.rl.agents.config import MARIO_LEARNER
from app.rl.agents.state_index import row_of_key
from app.rl.agents.tables import LIVE_TRACES
from app.rl.domains.mario import learn as mario_learn
from app.rl.domains.mario.learn import MarioAgent
from tests.fixtures.plain_mario import PlainWatkins, plain_games


def plain_watkins_games(n_games: int, seed: int) -> tuple[list[int], PlainWatkins]:
    """``n_games`` learning games of the plain Q learner; their scores and the learner."""
    learner = PlainWatkins(MARIO_LEARNER)
    return plain_games(n_games, seed, learner), learner


def assert_same_weights(agent: MarioAgent, plain: PlainWatkins) -> None:
    """Every weight of the plain learner, bit for bit, at its state's row in the agent."""
    keys = {s for s, _ in plain.q}
    assert agent.states_visited >= len(keys)
    for (s, a), value in plain.q.items():
        row = row_of_key(agent.index, s)
        assert row >= 0, s
        assert agent.learner.q[row, a] == value, (s, a)


def test_the_compiled_agent_plays_and_learns_as_the_plain_learner():
    scores, plain = plain_watkins_games(3, seed=5)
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

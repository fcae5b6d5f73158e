"""Mario's QR, QS and QRS agents: the participant's functions asked about states (the bridge
turns the loop's rows back into them), bit for bit as a plain-Python learner on MarioEnv,
unchanged by growing tables; their mistakes reported with the line, and QA refused."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from app.rl.agents.config import AgentSpec, MarioOptions
from app.rl.agents.state_index import row_of_key
from app.rl.domains.mario import learn as mario_learn
from app.rl.domains.mario.learn import MarioAgent
from app.rl.domains.registry import get_domain
from app.rl.hooks import HookError, Hooks, load_hooks
from app.rl.runs import RunRequest, stream
from app.rl.training import new_trainer
from tests.fixtures.plain_mario import PlainWatkins, plain_games

MARIO = get_domain("mario-v1")

SHAPING = """
def shaping(state, action, next_state):
    # a step to the right, and fewer obstacles ahead
    right = 1.0 if action in (2, 5, 8, 11) else 0.0
    return right + 0.5 * (bin(state[7]).count("1") - bin(next_state[7]).count("1"))
"""

SIMILAR = """
def similar(state, action):
    pairs = []
    if action in (2, 8):  # RIGHT and RIGHT+RUN
        pairs.append((state, 10 - action, 0.5))
    other = list(state)
    other[2] = 1 - other[2]  # the same, able to shoot or not
    pairs.append((tuple(other), action, 0.25))
    pairs.append((state, action, 0.75))  # the pair itself: the platform's, left out
    return pairs
"""


def hooks_for(condition: str, source: str) -> Hooks:
    return load_hooks(source, condition, MARIO.rules)


def agent_for(condition: str, source: str, seed: int) -> Any:
    spec = AgentSpec(condition, MARIO.learner, MarioOptions())
    return new_trainer(MARIO, spec, hooks_for(condition, source), np.random.default_rng(seed))


def plain_for(condition: str, source: str) -> PlainWatkins:
    hooks = hooks_for(condition, source)
    return PlainWatkins(
        MARIO.learner,
        shaping=hooks.shaping if "R" in condition else None,
        similar=hooks.similar if "S" in condition else None,
    )


def assert_same_weights(agent: MarioAgent, plain: PlainWatkins) -> None:
    """Every weight of the plain learner, bit for bit, at its state's row; the rest still 0."""
    touched = np.zeros(agent.learner.q.shape, dtype=bool)
    for (s, a), value in plain.q.items():
        row = row_of_key(agent.index, s)
        assert row >= 0, s
        assert agent.learner.q[row, a] == value, (s, a)
        touched[row, a] = True
    assert not agent.learner.q[~touched].any()


@pytest.mark.parametrize(
    ("condition", "source"), [("QR", SHAPING), ("QS", SIMILAR), ("QRS", SHAPING + SIMILAR)]
)
def test_the_hooked_agents_learn_as_the_plain_learner(condition: str, source: str) -> None:
    plain = plain_for(condition, source)
    scores = plain_games(2, 7, plain)
    agent = agent_for(condition, source, 7)
    assert agent.play(2).tolist() == scores
    assert_same_weights(agent, plain)


def test_similar_states_never_visited_get_rows_of_their_own() -> None:
    agent = agent_for("QS", SIMILAR, 3)
    agent.play(2)
    keys = [int(agent.index.row_keys[r]) for r in range(agent.states_visited)]
    missing = []
    for key in keys:
        state = list(MARIO.decode(key))
        state[2] = 1 - state[2]  # the twin similar() names
        if row_of_key(agent.index, MARIO.encode(tuple(state))) < 0:
            missing.append(key)
    assert len(keys) > 200
    # Each game's last state starts no update, so no one asked about its twin; every other
    # state's twin has a row, visited or not.
    assert len(missing) <= 2, missing


def test_tables_that_start_tiny_grow_without_changing_a_hooked_agent(monkeypatch) -> None:
    roomy = agent_for("QRS", SHAPING + SIMILAR, 4)
    expected = roomy.play(3)
    monkeypatch.setattr(mario_learn, "FIRST_ROWS", 4)
    tiny = agent_for("QRS", SHAPING + SIMILAR, 4)
    assert tiny.learner.q.shape[0] == 4
    assert tiny.play(3).tolist() == expected.tolist()
    rows = roomy.states_visited
    assert tiny.states_visited == rows and np.array_equal(tiny.learner.q[:rows], roomy.learner.q[:rows])
    assert tiny.cache.used.tolist() == roomy.cache.used.tolist()


def test_greedy_games_ask_no_function() -> None:
    agent = agent_for("QRS", SHAPING + SIMILAR, 5)
    agent.play(2)
    calls = agent.bridge.hooks.calls
    agent.play(2, learning=False)
    assert agent.bridge.hooks.calls == calls


def test_a_participant_error_ends_the_run_with_its_line() -> None:
    source = (
        "def shaping(state, action, next_state):\n"
        "    if next_state[1] == 0:\n"
        "        return 1 / 0\n"
        "    return 0.0\n"
    )
    records = list(stream(RunRequest("mario-v1", "QR", source=source, seed=1)))
    assert [r["type"] for r in records] == ["result"]
    error = records[0]["error"]
    assert error["line"] == 3 and error["function"] == "shaping" and "ZeroDivisionError" in error["message"]


def test_a_similarity_that_names_no_mario_state_is_refused_with_its_line() -> None:
    source = "def similar(state, action):\n    return [((0, 0), action, 0.5)]\n"
    agent = agent_for("QS", source, 2)
    with pytest.raises(HookError) as caught:
        agent.play(1)
    assert caught.value.function == "similar" and caught.value.line == 2


def test_qa_is_refused_until_its_rows_can_grow() -> None:
    source = "def abstract(state):\n    return state[:4]\n"
    with pytest.raises(ValueError, match=r"trains only \['Q', 'QR', 'QS', 'QRS'\] so far, not QA"):
        RunRequest.from_dict({"domain": "mario-v1", "condition": "QA", "source": source})

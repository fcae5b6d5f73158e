"""Mario's QA, QR, QS and QRS agents: the participant's functions asked about states (the bridge
turns the loop's rows back into them), bit for bit as a plain-Python learner on MarioEnv,
unchanged by growing tables; their mistakes reported with the line."""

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

ABSTRACT = """
def abstract(state):
    # all but the fire flag and the enemy rings
    can_jump, on_ground, shoot, direction, close, mid, far, obstacles, dx, dy = state
    return (can_jump, on_ground, direction, obstacles, dx, dy)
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


def agent_for(condition: str, source: str, seed: int, options: MarioOptions | None = None) -> Any:
    spec = AgentSpec(condition, MARIO.learner, options or MarioOptions())
    return new_trainer(MARIO, spec, hooks_for(condition, source), np.random.default_rng(seed))


def plain_for(condition: str, source: str) -> PlainWatkins:
    hooks = hooks_for(condition, source)
    return PlainWatkins(
        MARIO.learner,
        abstract=hooks.abstract if condition == "QA" else None,
        shaping=hooks.shaping if "R" in condition else None,
        similar=hooks.similar if "S" in condition else None,
    )


def assert_same_weights(agent: MarioAgent, plain: PlainWatkins) -> None:
    """Every weight of the plain learner, bit for bit, at its state's row; the rest still 0."""
    touched = np.zeros(agent.learner.q.shape, dtype=bool)
    for (s, a), value in plain.q.items():
        row = agent.bridge.abstract_ids[s] if plain.abstract else row_of_key(agent.index, s)
        assert row >= 0, s
        assert agent.learner.q[row, a] == value, (s, a)
        touched[row, a] = True
    assert not agent.learner.q[~touched].any()


@pytest.mark.parametrize(
    ("condition", "source"),
    [("QA", ABSTRACT), ("QR", SHAPING), ("QS", SIMILAR), ("QRS", SHAPING + SIMILAR)],
)
def test_the_hooked_agents_learn_as_the_plain_learner(condition: str, source: str) -> None:
    plain = plain_for(condition, source)
    scores = plain_games(2, 7, plain)
    agent = agent_for(condition, source, 7)
    assert agent.play(2).tolist() == scores
    assert_same_weights(agent, plain)


def test_the_study_codes_qs_lambda_gives_the_similar_states_the_next_action() -> None:
    quirk = MarioOptions(similar_next_action=True)
    plain = plain_for("QS", SIMILAR)
    plain.similar_next_action = True
    scores = plain_games(2, 8, plain)
    agent = agent_for("QS", SIMILAR, 8, quirk)
    assert agent.play(2).tolist() == scores
    assert_same_weights(agent, plain)
    usual = agent_for("QS", SIMILAR, 8)
    usual.play(2)
    rows = min(usual.states_visited, agent.states_visited)
    assert not np.array_equal(usual.learner.q[:rows], agent.learner.q[:rows]), "the option changes learning"


def test_the_next_action_option_leaves_agents_without_similarity_alone() -> None:
    quirk = MarioOptions(similar_next_action=True)
    plain, quirky = agent_for("QR", SHAPING, 9), agent_for("QR", SHAPING, 9, quirk)
    assert plain.play(2).tolist() == quirky.play(2).tolist()
    assert np.array_equal(plain.learner.q, quirky.learner.q)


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


def test_qa_keeps_a_weight_row_per_abstract_state_and_grows_its_map() -> None:
    roomy = agent_for("QA", ABSTRACT, 6)
    expected = roomy.play(3)
    tiny_rows = mario_learn.FIRST_ROWS
    try:
        mario_learn.FIRST_ROWS = 4
        tiny = agent_for("QA", ABSTRACT, 6)
    finally:
        mario_learn.FIRST_ROWS = tiny_rows
    assert tiny.cache.row_of.size == 4
    assert tiny.play(3).tolist() == expected.tolist()
    abstract_rows = len(roomy.bridge.abstract_ids)
    assert 10 < abstract_rows < roomy.states_visited, "many visited states share an abstract row"
    assert np.array_equal(tiny.learner.q[:abstract_rows], roomy.learner.q[:abstract_rows])
    assert not roomy.learner.q[abstract_rows:].any()
    visited = tiny.states_visited
    assert np.array_equal(tiny.cache.row_of[:visited], roomy.cache.row_of[:visited])
    assert tiny.cache.row_of.size >= visited and (tiny.cache.row_of[:visited] >= 0).mean() > 0.9


def test_tile_coding_is_refused_for_mario() -> None:
    source = "def tiles(state):\n    return [(0, state[0])]\n"
    with pytest.raises(ValueError, match="mario-v1 has no tile coding"):
        RunRequest.from_dict({"domain": "mario-v1", "condition": "QA", "source": source, "tile_coding": True})

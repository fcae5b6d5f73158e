"""Mario in the registry: its procedures train the Q agent as MarioAgent does, and what it
cannot do yet is refused with a reason."""

from __future__ import annotations

import numpy as np
import pytest

from app.rl.agents.config import AgentSpec, MarioOptions
from app.rl.domains.mario.learn import MarioAgent
from app.rl.domains.registry import get_domain
from app.rl.procedure import Procedure
from app.rl.runs import RunRequest, stream
from app.rl.training import repetition_rngs, run_procedure

MARIO = get_domain("mario")
Q = AgentSpec("Q", MARIO.learner, MarioOptions())


def test_the_procedures_are_mario_md_s():
    test, final = MARIO.procedures["test"], MARIO.procedures["evaluate"]
    assert (test.train_games, test.batch_games, test.test_games, test.points) == (7500, 100, 0, 75)
    assert (final.train_games, final.batch_games, final.test_games) == (200_000, 10_000, 1000)
    assert (final.points, final.repetitions) == (20, 50)
    assert MARIO.procedures["evaluate-exp3"].points == final.points
    assert MARIO.id == "mario-v1" and not MARIO.lower_is_better and MARIO.n_actions == 12


def test_a_procedure_scores_the_agents_own_training_games():
    short = Procedure(name="short", train_games=300, batch_games=100, test_games=0)
    result = run_procedure(MARIO, Q, None, short, seed=4, repetitions=2)
    for repetition, rng in enumerate(repetition_rngs(4, 2)):
        scores = MarioAgent(MARIO.learner, rng).play(300)
        assert result.curves[repetition] == list(scores.reshape(3, 100).mean(axis=1))
    assert result.games == [100, 200, 300] and result.env_steps > 300 * 100


def test_an_evaluation_scores_greedy_games_between_training_batches():
    tested = Procedure(name="tested", train_games=200, batch_games=100, test_games=30)
    result = run_procedure(MARIO, Q, None, tested, seed=2, repetitions=1)
    agent = MarioAgent(MARIO.learner, repetition_rngs(2, 1)[0])
    expected = []
    for _ in range(2):
        agent.play(100)
        before = agent.q_updates
        expected.append(float(agent.play(30, learning=False).mean()))
        assert agent.q_updates == before, "greedy test games do not learn"
    assert result.curves == [expected]
    assert result.q_updates == agent.q_updates > 0


def test_the_participant_test_streams_75_points_that_improve_and_a_replay():
    records = list(stream(RunRequest("mario-v1", "Q", seed=1, replay=True)))
    points = [r for r in records if r["type"] == "batch"]
    assert [p["games"] for p in points] == [100 * (i + 1) for i in range(75)]
    result = records[-1]
    assert result["type"] == "result" and result["error"] is None and result["domain"] == "mario-v1"
    scores = np.array([p["score"] for p in points])
    assert scores[-10:].mean() > scores[:10].mean() + 200, scores
    assert result["average"] == pytest.approx(scores.mean())
    replay = result["replay"]
    assert replay["domain"] == "mario-v1" and len(replay["frames"]) == replay["moves"] + 1


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        (
            {"condition": "QA", "source": "def abstract(state):\n    return state\n", "tile_coding": True},
            "no tile",
        ),
        ({"condition": "Q", "procedure": "evaluate-exp2"}, "procedure must be one of"),
        ({"condition": "Q", "options": {"study_timing": True}}, "option 'study_timing'"),
    ],
)
def test_what_mario_cannot_do_yet_is_refused_with_a_reason(fields, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        RunRequest.from_dict({"domain": "mario-v1", **fields})

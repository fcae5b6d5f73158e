"""Replays: one greedy game of a trained agent, legal by the rules, reproducible, the very
game the compiled loop plays with the same generator."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from app.rl.agents.config import PURSUIT_TILES_LEARNER, AgentSpec
from app.rl.domains import pursuit, soccer
from app.rl.domains.registry import get_domain
from app.rl.engine import Trainer
from app.rl.hooks import load_hooks
from app.rl.replay import MAX_FRAMES, GreedyPolicy, play_replay, replay_rng
from app.rl.runs import RunRequest, stream
from tests.fixtures.rng import FakeRng

REFERENCE = Path(__file__).resolve().parents[2] / "study_assets" / "reference"
ACTION = {name: index for index, name in enumerate(soccer.ACTION_NAMES)}


def trained(
    domain_name: str,
    condition: str = "Q",
    source: str | None = None,
    games: int = 300,
    tile_coding: bool = False,
    seed: int = 1,
    options: dict[str, bool] | None = None,
) -> Trainer:
    """An agent trained for ``games`` games on the compiled path."""
    domain = get_domain(domain_name)
    learner = PURSUIT_TILES_LEARNER if tile_coding else domain.learner
    chosen = domain.options_type(**(options or {}))
    spec = AgentSpec(condition, learner, chosen, tile_coding=tile_coding)
    hooks = (
        load_hooks(source, condition, domain.rules, tile_coding=tile_coding) if source is not None else None
    )
    trainer = Trainer(domain, spec, hooks, np.random.default_rng(seed))
    if games:
        trainer.play(games, learning=True)
    return trainer


def reference(path: str) -> str:
    return (REFERENCE / path).read_text()


@pytest.fixture(scope="module")
def soccer_qs() -> Trainer:
    return trained("soccer", "QS", reference("soccer/qs_shift_mirror.py"), games=300)


@pytest.fixture(scope="module")
def pursuit_q() -> Trainer:
    return trained("pursuit", games=200)


# --- legal games ---------------------------------------------------------------------------


def soccer_state(frame: dict) -> tuple[int, int, int, int, int]:
    return (*frame["me"], *frame["opp"], int(frame["ball"] == "me"))


def soccer_step_is_legal(before: dict, after: dict) -> bool:
    """Whether SoccerEnv, from ``before``, can reach ``after`` with the frame's moves."""
    order = 0.25 if after["first"] == "me" else 0.75
    for goal_row_draw in (0.25, 0.75):  # either goal row of an attacking opponent
        env = soccer.SoccerEnv()
        env.field = soccer.Field(*soccer_state(before))
        env.moves = before["t"]
        opponent_has_ball = before["ball"] == "opp"
        env.rng = FakeRng(*([goal_row_draw] if opponent_has_ball else []), order)  # type: ignore[assignment]
        state, reward, _, _, info = env.step(ACTION[after["action"]])
        if (
            soccer.ACTION_NAMES[info["opponent"]] == after["opp_action"]
            and state == soccer_state(after)
            and reward == after["reward"]
        ):
            return True
    return False


def test_a_soccer_replay_is_a_legal_greedy_game_to_a_goal_or_81_moves(soccer_qs: Trainer) -> None:
    replay = play_replay(soccer_qs, replay_rng(5))
    frames = replay.frames
    assert frames[0]["me"] == list(soccer.LEARNER_START) and frames[0]["opp"] == list(soccer.OPPONENT_START)
    assert frames[0]["action"] is None and [f["t"] for f in frames] == list(range(len(frames)))
    q = soccer_qs.learners[0].q
    for before, after in pairwise(frames):
        assert soccer_step_is_legal(before, after)
        greedy = int(np.argmax(q[soccer.encode(soccer_state(before))]))  # first max, as Soccer breaks ties
        assert after["action"] == soccer.ACTION_NAMES[greedy]
    assert all(f["reward"] == 0 for f in frames[:-1])
    assert frames[-1]["reward"] != 0 or frames[-1]["t"] == soccer.MAX_MOVES
    assert replay.moves == frames[-1]["t"] and not replay.truncated


def pursuit_step_is_legal(before: dict, after: dict) -> bool:
    """Whether PursuitEnv, from ``before``, reaches ``after`` with the frame's moves."""
    env = pursuit.PursuitEnv()
    env.prey, env.predators = tuple(before["prey"]), [tuple(p) for p in before["predators"]]
    prey_action = ACTION[after["prey_action"]]
    env.rng = FakeRng(0.1, (prey_action + 0.5) / 5)  # type: ignore[assignment]  # a random prey move
    _, reward, _, _, info = env.step(tuple(ACTION[a] for a in after["actions"]))
    return (
        list(env.prey) == after["prey"]
        and [list(p) for p in env.predators] == after["predators"]
        and info["captured_by"] == after["caught_by"]
        and reward == after["reward"]
    )


def test_a_pursuit_replay_is_a_legal_game_to_a_capture_or_the_cap(pursuit_q: Trainer) -> None:
    replay = play_replay(pursuit_q, replay_rng(2), max_frames=pursuit.MAX_ITERATIONS + 1)
    frames = replay.frames
    cells = [tuple(c) for c in (*frames[0]["predators"], frames[0]["prey"])]
    assert len(set(cells)) == 3
    for before, after in pairwise(frames):
        assert pursuit_step_is_legal(before, after)
    assert all(f["caught_by"] == 0 for f in frames[:-1])
    assert frames[-1]["caught_by"] in (1, 2) or frames[-1]["t"] == pursuit.MAX_ITERATIONS
    outcome = "caught the prey" if frames[-1]["caught_by"] else "got away"
    assert outcome in replay.outcome and f"{replay.moves:,} step" in replay.outcome


# --- the compiled loop's own game ------------------------------------------------------------


STUDY_TIMING = {"study_timing": True}
CASES = {
    "soccer Q": ("soccer", "Q", None, False, None),
    "soccer QS": ("soccer", "QS", "soccer/qs_shift_mirror.py", False, None),
    "soccer QA": ("soccer", "QA", "soccer/qa_distance.py", False, None),
    "pursuit Q": ("pursuit", "Q", None, False, None),
    "pursuit QA": ("pursuit", "QA", "pursuit/qa_relative.py", False, None),
    "pursuit QA tiles": ("pursuit", "QA", "pursuit/qa_tiles_brys.py", True, None),
    "pursuit Q study_timing": ("pursuit", "Q", None, False, STUDY_TIMING),
    "pursuit QR study_timing": ("pursuit", "QR", "pursuit/qr_toward_prey.py", False, STUDY_TIMING),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_replay_is_the_game_the_compiled_loop_plays_with_the_same_generator(case: str) -> None:
    domain, condition, path, tiles, options = CASES[case]
    trainer = trained(
        domain,
        condition,
        reference(path) if path else None,
        games=200 if domain == "soccer" else 60,
        tile_coding=tiles,
        options=options,
    )
    for seed in range(4):
        replay = play_replay(trainer, replay_rng(seed), max_frames=1)
        trainer.rng = replay_rng(seed)
        steps = trainer.env_steps
        result = int(trainer.play(1, learning=False)[0])
        assert trainer.env_steps - steps == replay.moves
        if domain == "soccer":
            assert result == {"you": 1, "the": -1, "draw": 0}[replay.outcome.split()[0]]
        else:
            assert result == replay.moves


def test_the_abstraction_keys_the_table_a_state_training_never_met_reads_a_fresh_row() -> None:
    source = "def abstract(state):\n    return state[4]\n"  # who holds the ball, nothing else
    trainer = trained("soccer", "QA", source, games=100)
    policy = GreedyPolicy(trainer)
    rows = trainer.bridge.abstract_ids
    q = trainer.learners[0].q
    for state in [(1, 4, 6, 3, 1), (7, 7, 0, 0, 0), (3, 3, 5, 5, 1)]:
        assert np.array_equal(policy.values(0, state), q[rows[state[4]]])
    replay = play_replay(trainer, replay_rng(0))
    holder_actions = {(before["ball"], after["action"]) for before, after in pairwise(replay.frames)}
    # One row per holder: the greedy action depends only on who had the ball before the move.
    assert len({b for b, _ in holder_actions}) == len(holder_actions)

    fresh = trained("soccer", "QA", "def abstract(state):\n    return state\n", games=0)
    assert np.array_equal(GreedyPolicy(fresh).values(0, (2, 2, 5, 5, 0)), np.zeros(5))


def test_a_participant_error_in_the_replay_ends_the_game_and_says_where() -> None:
    source = "def abstract(state):\n    raise ValueError('not today')\n"
    replay = play_replay(trained("soccer", "QA", source, games=0), replay_rng(0))
    assert len(replay.frames) == 1 and replay.moves == 0
    assert replay.error is not None and replay.error["line"] == 2
    assert "stopped after 0 moves" in replay.outcome and "not today" in replay.outcome
    assert replay.as_dict()["error"]["kind"] == "exception"


# --- reproducible, capped ---------------------------------------------------------------------


def test_a_replay_is_reproducible_from_the_seed_and_differs_across_seeds(pursuit_q: Trainer) -> None:
    first = play_replay(pursuit_q, replay_rng(11))
    assert play_replay(pursuit_q, replay_rng(11)).as_dict() == first.as_dict()
    others = [play_replay(pursuit_q, replay_rng(seed)).frames[0] for seed in range(12, 16)]
    assert any(frame != first.frames[0] for frame in others)


def test_frames_beyond_the_cap_are_left_off_but_the_game_is_played_to_its_end(soccer_qs: Trainer) -> None:
    whole = play_replay(soccer_qs, replay_rng(3))
    assert not whole.truncated and len(whole.frames) == whole.moves + 1 <= MAX_FRAMES
    capped = play_replay(soccer_qs, replay_rng(3), max_frames=3)
    assert capped.truncated and capped.frames == whole.frames[:3]
    assert (capped.outcome, capped.moves) == (whole.outcome, whole.moves)
    exact = play_replay(soccer_qs, replay_rng(3), max_frames=whole.moves + 1)
    assert not exact.truncated


# --- through a run request ----------------------------------------------------------------------


def test_a_run_asked_for_a_replay_ends_with_it_and_without_one_has_none() -> None:
    source = reference("soccer/qa_distance.py")
    plain = list(stream(RunRequest("soccer", "QA", source=source, seed=7)))[-1]
    assert plain["error"] is None and "replay" not in plain
    result = list(stream(RunRequest("soccer", "QA", source=source, seed=7, replay=True)))[-1]
    replay = result["replay"]
    assert replay["domain"] == "soccer-v1" and replay["frames"][0]["t"] == 0
    assert isinstance(replay["outcome"], str) and replay["truncated"] is False
    assert {k: v for k, v in result.items() if k not in ("replay", "seconds")} == {
        k: v for k, v in plain.items() if k != "seconds"
    }
    again = list(stream(RunRequest("soccer", "QA", source=source, seed=7, replay=True)))[-1]
    assert again["replay"] == replay


def test_a_failed_run_has_no_replay_and_replay_must_be_a_boolean() -> None:
    source = "def abstract(state):\n    return state[9]\n"
    result = list(stream(RunRequest("soccer", "QA", source=source, replay=True)))[-1]
    assert result["error"] is not None and "replay" not in result
    with pytest.raises(ValueError, match="replay"):
        RunRequest.from_dict({"domain": "soccer", "condition": "Q", "replay": "yes"})
    request = RunRequest.from_dict({"domain": "soccer", "condition": "Q", "replay": True})
    assert RunRequest.from_dict(request.as_dict()).replay is True

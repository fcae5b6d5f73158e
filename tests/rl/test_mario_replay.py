"""Mario's "Watch a game": the recorded game is the compiled loop's greedy game, and its
frames, actions and cell changes replay it exactly on a fresh MarioEnv."""

from __future__ import annotations

import copy
import json
from typing import Any

import numpy as np
import pytest

from app.rl.agents.config import AgentSpec, MarioOptions
from app.rl.domains.mario.env import MarioEnv
from app.rl.domains.mario.helpers import ACTION_NAMES
from app.rl.domains.mario.replay import DIGITS, mario_replay
from app.rl.domains.registry import get_domain
from app.rl.hooks import load_hooks
from app.rl.replay import replay_rng
from app.rl.training import new_trainer

MARIO = get_domain("mario-v1")
NEAR_ONLY = """
def abstract(state):
    can_jump, on_ground, shoot, direction, close, mid, far, obstacles, dx, dy = state
    return (can_jump, on_ground, direction, close, obstacles, dx, dy)
"""
RUN_TWIN = """
def similar(state, action):
    return [(state, action + 6 if action < 6 else action - 6, 0.5)]
"""


def trained(condition: str, source: str | None, games: int = 40) -> Any:
    hooks = load_hooks(source, condition, MARIO.rules) if source else None
    spec = AgentSpec(condition, MARIO.learner, MarioOptions())
    agent = new_trainer(MARIO, spec, hooks, np.random.default_rng(4))
    agent.play(games)
    return agent


@pytest.mark.parametrize(("condition", "source"), [("Q", None), ("QA", NEAR_ONLY), ("QS", RUN_TWIN)])
def test_the_replay_is_the_compiled_loops_greedy_game(condition: str, source: str | None) -> None:
    agent = trained(condition, source)
    for seed in range(3):
        rng = replay_rng(seed)
        agent.rng = copy.deepcopy(rng)
        ticks = agent.ticks
        score = int(agent.play(1, learning=False)[0])
        replay = mario_replay(agent, rng)
        assert replay["frames"][-1]["bonus"] == score
        assert replay["moves"] == agent.ticks - ticks == len(replay["frames"]) - 1


def test_the_frames_replay_the_game_on_a_fresh_environment() -> None:
    agent = trained("Q", None)
    rng = replay_rng(7)
    replay = mario_replay(agent, copy.deepcopy(rng))
    json.dumps(replay)  # plain data
    env = MarioEnv()
    env.reset(rng=rng)
    cells = [[int(digit, 36) for digit in column] for column in replay["level"]["cells"]]
    assert np.array_equal(np.array(cells), env.game.cells)
    frames = replay["frames"]
    assert frames[0]["action"] is None and frames[0]["t"] == 0
    for frame in frames[1:]:
        _, reward, terminated, _, info = env.step(ACTION_NAMES.index(frame["action"]))
        for column, row, kind in frame["changes"]:
            cells[column][row] = kind
        mario = env.game.mario
        assert frame["mario"] == [round(mario.x, 1), round(mario.y, 1)] and frame["t"] == info["ticks"]
        assert (frame["reward"], frame["bonus"], frame["mode"]) == (reward, info["score"], info["mode"])
        assert len(frame["enemies"]) == sum(enemy.alive for enemy in env.game.enemies)
    assert terminated and np.array_equal(np.array(cells), env.game.cells)
    assert replay["outcome"].endswith(f"with {info['score']:,} bonus points")
    assert set(DIGITS[:12]) >= {digit for column in replay["level"]["cells"] for digit in column}

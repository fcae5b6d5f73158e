"""The domains through Gymnasium: registered, seeded, checked by Gymnasium's own checker."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from app.rl import gym_envs
from app.rl.domains import pursuit, soccer
from app.rl.domains.mario import MarioEnv


@pytest.mark.parametrize("env_id", [gym_envs.SOCCER_ID, gym_envs.PURSUIT_ID, gym_envs.MARIO_ID])
def test_registered_environment_passes_gymnasiums_checker(env_id):
    env = gymnasium.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)


def test_soccer_through_gymnasium_matches_the_plain_environment():
    env = gymnasium.make(gym_envs.SOCCER_ID)
    obs, _ = env.reset(seed=7)
    plain = soccer.SoccerEnv()
    state, _ = plain.reset(rng=np.random.default_rng(np.random.SeedSequence(7)))
    # Gymnasium seeds PCG64 from the same seed, so both start from the same generator.
    assert tuple(obs) == state
    for action in [3, 3, 1, 4, 0, 2, 3, 3, 3, 3]:
        obs, reward, terminated, truncated, _ = env.step(action)
        state, reward2, terminated2, truncated2, _ = plain.step(action)
        assert tuple(obs) == state and reward == reward2
        assert (terminated, truncated) == (terminated2, truncated2)
        if terminated or truncated:
            break


def test_pursuit_observation_holds_both_predators():
    env = gymnasium.make(gym_envs.PURSUIT_ID)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (2, 4)
    assert all(pursuit.is_state(tuple(int(v) for v in row)) for row in obs)
    obs, reward, _, _, info = env.step(np.array([4, 4]))
    assert reward in (0.0, 1.0)
    assert info["captured_by"] in (0, 1, 2)


def test_mario_through_gymnasium_matches_the_plain_environment():
    env = gymnasium.make(gym_envs.MARIO_ID)
    obs, info = env.reset(seed=11)
    plain = MarioEnv()
    state, plain_info = plain.reset(rng=np.random.default_rng(np.random.SeedSequence(11)))
    assert tuple(obs) == state and info["level_seed"] == plain_info["level_seed"]
    assert env.observation_space.contains(obs)
    terminated = False
    while not terminated:  # RIGHT+JUMP+RUN until the episode ends, both sides in step
        obs, reward, terminated, truncated, info = env.step(11)
        state, reward2, terminated2, truncated2, plain_info = plain.step(11)
        assert tuple(obs) == state and reward == reward2
        assert (terminated, truncated) == (terminated2, truncated2)
        assert info["score"] == plain_info["score"]
    assert info["win"] or info["death"]

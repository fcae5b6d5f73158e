"""The domains through Gymnasium: registered, seeded, checked by Gymnasium's own checker."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from app.rl import gym_envs
from app.rl.domains import pursuit, soccer


@pytest.mark.parametrize("env_id", [gym_envs.SOCCER_ID, gym_envs.PURSUIT_ID])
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

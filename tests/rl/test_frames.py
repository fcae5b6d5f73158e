"""Frames as plain data: names for actions, extras kept, JSON as they are."""

from __future__ import annotations

import json

import pytest

from app.rl.domains import pursuit, soccer
from app.rl.frames import frame_of


def test_a_frame_is_plain_data_with_action_names_and_its_extras() -> None:
    frame = frame_of(
        "soccer-v1", (1, 4, 6, 3, 0), t=2, action=soccer.RIGHT, opp_action=soccer.UP, first="opp", reward=0
    )
    assert frame == {
        "t": 2,
        "me": [1, 4],
        "opp": [6, 3],
        "ball": "opp",
        "action": "RIGHT",
        "opp_action": "UP",
        "first": "opp",
        "reward": 0,
    }
    chase = frame_of(
        "pursuit",
        ((0, 0), (5, 5), (3, 3)),
        t=1,
        actions=[pursuit.STAY, pursuit.LEFT],
        prey_action=pursuit.DOWN,
    )
    assert chase["actions"] == ["STAY", "LEFT"] and chase["prey_action"] == "DOWN"
    assert json.loads(json.dumps(chase)) == chase
    with pytest.raises(ValueError, match="chess"):
        frame_of("chess", (0, 0, 0, 0, 0))

"""The names a participant's Mario file imports: actions, state fields and the bit readers."""

from __future__ import annotations

import pytest

from app.rl.domains.mario import helpers
from app.rl.domains.mario.game import action_keys
from app.rl.domains.mario.observe import NAMES, direction_bit, is_state


def test_each_action_name_is_its_keys() -> None:
    for action in range(12):
        horizontal, jump, run = helpers.keys_of(action)
        assert helpers.action_of(horizontal, jump, run) == action
        assert action_keys(action) == ((None, "left", "right").index(horizontal), jump, run)
        name = helpers.ACTION_NAMES[action]
        assert ("JUMP" in name, "RUN" in name) == (jump, run)
        assert getattr(helpers, name.replace("+", "_")) == action
    assert helpers.action_of("right", jump=True, run=True) == helpers.RIGHT_JUMP_RUN == 11
    with pytest.raises(ValueError, match="horizontal must be"):
        helpers.action_of("up")


def test_the_field_indices_follow_the_state_s_order() -> None:
    fields = ["CAN_JUMP", "ON_GROUND", "ABLE_TO_SHOOT", "DIRECTION", "CLOSE_ENEMIES", "MID_ENEMIES"]
    fields += ["FAR_ENEMIES", "OBSTACLES", "ENEMY_DX", "ENEMY_DY"]
    assert [getattr(helpers, field) for field in fields] == list(range(10))
    assert [field.lower() for field in fields] == list(NAMES)


@pytest.mark.parametrize(
    ("row", "column"), [(r, c) for r in (-1, 0, 1) for c in (-1, 0, 1) if (r, c) != (0, 0)]
)  # the centre cell sets no bit
def test_each_ring_bit_is_named_by_its_direction(row: int, column: int) -> None:
    vertical = {-1: "up", 0: "", 1: "down"}[row]
    horizontal = {-1: "left", 0: "", 1: "right"}[column]
    expected = "-".join(part for part in (vertical, horizontal) if part)
    assert helpers.enemies_in(1 << direction_bit(row, column)) == {expected}


def test_bit_readers() -> None:
    assert helpers.enemies_in(0) == set() and len(helpers.enemies_in(255)) == 8
    assert helpers.obstacle_rows(0b1010) == [1, 3] and helpers.obstacle_rows(0) == []
    state = (1, 1, 0, 4, 0, 0, 0, 0, 13, 7)
    assert is_state(state) and helpers.nearest_enemy(state) == (3, -3)
    assert helpers.nearest_enemy((1, 1, 0, 4, 0, 0, 0, 0, 21, 21)) is None

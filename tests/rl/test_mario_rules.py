"""The Mario rules of MARIO.md, checked on the plain-Python engine with hand-built scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.rl.domains import mario
from app.rl.domains.mario import game as g
from app.rl.domains.mario import level as lv
from app.rl.domains.mario import observe as ob
from app.rl.domains.mario.env import MarioEnv
from app.rl.domains.mario.game import BIG, FIRE, SMALL, MarioGame
from tests.fixtures.rng import FakeRng

NOTHING, LEFT, RIGHT, JUMP, RIGHT_JUMP, RUN, LEFT_RUN, RIGHT_RUN = 0, 1, 2, 3, 5, 6, 7, 8
FLOOR = 13
FEET = FLOOR * 16 - 1.0  # y of a body standing on the floor
MID_X = 10 * 16 + 8.0  # the middle of column 10


def scene(mode: int = SMALL, x: float = MID_X, y: float = FEET, on_ground: bool = True) -> MarioGame:
    """Flat ground from row 13, Mario at rest at (x, y)."""
    game = MarioGame.flat(FLOOR, mode)
    game.place_mario(x, y, on_ground=on_ground)
    game.mario.may_jump = on_ground
    return game


def airborne(y: float = 100.0, mode: int = SMALL) -> MarioGame:
    return scene(mode, y=y, on_ground=False)


# --- horizontal physics ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("action", "acceleration"), [(RIGHT, 0.6), (LEFT, -0.6), (RIGHT_RUN, 1.2), (LEFT_RUN, -1.2)]
)
def test_a_tick_of_walking_or_running_accelerates_then_damps(action, acceleration):
    game = scene()
    game.tick(action)
    assert game.mario.x == pytest.approx(MID_X + acceleration)
    assert game.mario.xa == pytest.approx(acceleration * 0.89)


def test_without_keys_speed_is_damped_by_0_89_each_tick():
    game = scene()
    game.mario.xa = 3.0
    game.tick(NOTHING)
    assert game.mario.x == pytest.approx(MID_X + 3.0)
    assert game.mario.xa == pytest.approx(3.0 * 0.89)
    game.tick(NOTHING)
    assert game.mario.x == pytest.approx(MID_X + 3.0 + 2.67)
    assert game.mario.xa == pytest.approx(3.0 * 0.89**2)


@pytest.mark.parametrize("speed", [0.49, -0.49, 0.2])
def test_speed_below_0_5_snaps_to_0(speed):
    game = scene()
    game.mario.xa = speed
    game.tick(NOTHING)
    assert game.mario.x == MID_X and game.mario.xa == 0.0


def test_speed_of_0_5_does_not_snap():
    game = scene()
    game.mario.xa = 0.5
    game.tick(NOTHING)
    assert game.mario.x == pytest.approx(MID_X + 0.5)


@settings(max_examples=60, deadline=None)
@given(st.floats(-6, 6), st.sampled_from(range(12)))
def test_horizontal_update_on_open_ground(speed, action):
    game = scene(x=100 * 16.0)
    game.mario.xa = speed
    horizontal, _, run = g.action_keys(action)
    push = (1.2 if run else 0.6) * (0, -1, 1)[horizontal]
    moved = speed + push if abs(speed + push) >= 0.5 else 0.0
    game.tick(action)
    assert game.mario.x == pytest.approx(100 * 16.0 + moved)
    assert game.mario.xa == pytest.approx(moved * 0.89)


def test_mario_stops_against_a_tube():
    game = scene()
    game.cells[12, 11:13] = lv.TUBE
    xs = []
    for _ in range(30):
        game.tick(RIGHT)
        xs.append(game.mario.x)
    # Stopped with his right side at the tube (x + 4 = 191), pushing 0.6 px in and back again.
    assert max(xs) + 4 < 12 * 16 and 12 * 16 - 4 - 1 in xs[-2:]


def test_the_left_end_of_the_level_is_a_wall():
    game = scene(x=1.0)
    game.tick(LEFT_RUN)
    assert game.mario.x == 0.0 and game.mario.xa == 0.0


# --- vertical physics ------------------------------------------------------------------


def test_gravity_is_3_a_tick_while_airborne_after_0_85_damping():
    game = airborne()
    game.tick(NOTHING)
    assert game.mario.y == 100.0 and game.mario.ya == pytest.approx(3.0)
    game.tick(NOTHING)
    assert game.mario.y == pytest.approx(103.0)
    assert game.mario.ya == pytest.approx(3.0 * 0.85 + 3.0)


def test_y_speed_is_damped_by_0_85():
    game = airborne()
    game.mario.ya = -10.0
    game.tick(NOTHING)
    assert game.mario.y == pytest.approx(90.0)
    assert game.mario.ya == pytest.approx(-10.0 * 0.85 + 3.0)


def test_landing_puts_the_feet_on_the_cell_top():
    game = airborne(y=FEET - 5)
    game.mario.ya = 9.0
    game.tick(NOTHING)
    assert game.mario.y == FEET and game.mario.on_ground
    assert game.mario.ya == pytest.approx(9.0 * 0.85)  # no gravity on the ground


# --- jumping ---------------------------------------------------------------------------


def jump_heights(hold: int) -> list[float]:
    """Mario's y after each of 8 ticks: JUMP held for ``hold`` ticks, then released."""
    game = scene()
    ys = []
    for t in range(8):
        game.tick(JUMP if t < hold else NOTHING)
        ys.append(game.mario.y)
    return ys


def test_a_jump_sets_jump_time_7_and_y_speed_7_times_minus_1_9():
    game = scene()
    game.tick(JUMP)
    m = game.mario
    assert m.jump_time == 7 and not m.on_ground
    assert m.y == pytest.approx(FEET - 13.3)
    assert m.ya == pytest.approx(-13.3 * 0.85 + 3.0)


def test_holding_jump_sets_y_speed_to_jump_time_times_minus_1_9_while_it_lasts():
    ys = jump_heights(hold=8)
    steps = np.diff([FEET, *ys])
    expected = [t * -1.9 for t in (7, 7, 6, 5, 4, 3, 2, 1)]
    assert steps == pytest.approx(expected)


def test_jump_time_runs_out_after_7_held_ticks():
    game = scene()
    times = []
    for _ in range(10):
        game.tick(JUMP)
        times.append(game.mario.jump_time)
    assert times == [7, 6, 5, 4, 3, 2, 1, 0, 0, 0]
    assert game.mario.ya > 0  # falling again though JUMP is held


def test_releasing_jump_ends_the_boost():
    game = scene()
    game.tick(JUMP)
    game.tick(JUMP)
    ya_before = game.mario.ya
    game.tick(NOTHING)
    assert game.mario.jump_time == 0
    assert game.mario.ya == pytest.approx(ya_before * 0.85 + 3.0)
    game.tick(JUMP)  # pressing again in the air does not boost
    assert game.mario.jump_time == 0
    assert min(jump_heights(hold=2)) > min(jump_heights(hold=8))


def test_no_new_jump_while_jump_stays_held():
    game = scene()
    for _ in range(40):  # up, down, and a long time standing with JUMP held
        game.tick(JUMP)
    assert game.mario.on_ground and game.mario.y == FEET
    assert game.mario.jump_time == 0 and not game.mario.may_jump
    game.tick(NOTHING)
    assert game.mario.may_jump
    game.tick(JUMP)
    assert game.mario.jump_time == 7 and game.mario.y < FEET


def test_no_jump_in_the_air():
    game = airborne()
    game.mario.may_jump = True
    game.tick(JUMP)
    assert game.mario.jump_time == 0 and game.mario.ya == pytest.approx(3.0)


def test_a_block_above_ends_the_jump():
    game = scene()
    game.cells[10, 11] = lv.USED_BLOCK
    game.tick(JUMP)
    assert game.mario.y == 12 * 16 + 12  # head against the block's bottom
    assert game.mario.jump_time == 0


def test_hills_are_passed_from_below_and_stood_on():
    game = scene()
    game.cells[8:13, 10] = lv.HILL_TOP
    game.cells[8:13, 11:13] = lv.HILL_BODY
    for _ in range(20):
        game.tick(JUMP)
    assert game.mario.on_ground and game.mario.y == 10 * 16 - 1


# --- modes, enemies, stomps ------------------------------------------------------------


def test_mario_heights_by_mode():
    assert [scene(mode).mario.height for mode in (SMALL, BIG, FIRE)] == [12, 24, 24]


def goomba_scene(mode: int = SMALL, mario_x: float = MID_X, **kwargs) -> tuple[MarioGame, g.Enemy]:
    game = scene(mode, x=mario_x, **kwargs)
    goomba = game.add_enemy(lv.GOOMBA, MID_X + 10, FEET, facing=-1)
    return game, goomba


def test_a_goomba_walks_1_75_px_a_tick():
    game = scene(x=40.0)
    goomba = game.add_enemy(lv.GOOMBA, 150.0, FEET, facing=-1)
    game.tick(NOTHING)
    assert goomba.x == pytest.approx(150 - 1.75)
    game.tick(NOTHING)
    assert goomba.x == pytest.approx(150 - 3.5)


def test_a_goomba_turns_at_a_wall():
    game = scene(x=40.0)
    game.cells[8, 12] = lv.TUBE
    goomba = game.add_enemy(lv.GOOMBA, 9 * 16 + 5, FEET, facing=-1)
    game.tick(NOTHING)
    assert goomba.x == 9 * 16 + 4 and goomba.facing == 1  # against the tube, turned
    game.tick(NOTHING)
    assert goomba.x == pytest.approx(9 * 16 + 4 + 1.75)


def test_a_goomba_falls_off_an_edge_with_gravity_2():
    game = scene(x=40.0)
    goomba = game.add_enemy(lv.GOOMBA, 150.0, 100.0, facing=-1)
    game.tick(NOTHING)
    assert goomba.y == 100.0 and goomba.ya == pytest.approx(2.0)
    game.tick(NOTHING)
    assert goomba.y == pytest.approx(102.0) and goomba.ya == pytest.approx(2.0 * 0.85 + 2.0)


def falling_onto_goomba(mode: int = SMALL) -> tuple[MarioGame, g.Enemy]:
    game, goomba = goomba_scene(mode, mario_x=MID_X + 8, y=FEET - 10, on_ground=False)
    game.mario.ya = 5.0
    return game, goomba


def test_falling_onto_a_goomba_kills_it_for_10_and_bounces():
    game, goomba = falling_onto_goomba()
    reward = game.tick(NOTHING)
    assert reward == 10 and not goomba.alive and goomba not in game.enemies
    assert game.mario.jump_time == 8
    assert game.mario.ya == pytest.approx(8 * -1.9)
    assert game.status == g.RUNNING and game.mario.mode == SMALL


def test_touching_a_goomba_from_the_side_kills_small_mario():
    game, goomba = goomba_scene()
    reward = game.tick(NOTHING)
    assert reward == -512 and game.status == g.DEAD and goomba.alive


def test_a_goomba_walking_into_standing_mario_is_no_stomp_even_when_he_falls():
    game, _ = goomba_scene(mode=BIG)
    game.mario.ya = 2.0  # pressed on the ground: still a side hit
    assert game.tick(NOTHING) == -42


@pytest.mark.parametrize(("mode", "after"), [(FIRE, BIG), (BIG, SMALL)])
def test_hurt_while_big_or_fire_loses_one_mode_and_gives_32_ticks_of_invulnerability(mode, after):
    game, goomba = goomba_scene(mode)
    assert game.tick(NOTHING) == -42
    assert game.mario.mode == after and game.mario.invulnerable == 32 and game.status == g.RUNNING
    goomba.facing = 0  # the Goomba stays on Mario
    rewards = [game.tick(NOTHING) for _ in range(31)]
    assert rewards == [0] * 31 and game.mario.mode == after
    assert game.tick(NOTHING) == (-512 if after == SMALL else -42)  # invulnerability has run out


def test_fire_mario_hurt_twice_is_small_and_the_third_hit_kills():
    game, goomba = goomba_scene(FIRE)
    goomba.facing = 0
    total = sum(game.tick(NOTHING) for _ in range(70))
    assert game.status == g.DEAD and total == -42 - 42 - 512


# --- fireballs -------------------------------------------------------------------------


def test_run_newly_pressed_in_fire_mode_throws_one_fireball():
    game = scene(FIRE)
    game.mario.can_shoot = True
    game.tick(RUN)
    assert len(game.fireballs) == 1
    game.tick(RUN)  # held: no new fireball
    assert len(game.fireballs) == 1
    game.tick(NOTHING)
    game.tick(RUN)
    assert len(game.fireballs) == 2


def test_at_most_two_fireballs_fly_at_once():
    game = scene(FIRE)
    game.mario.can_shoot = True
    counts = []
    for t in range(12):
        game.tick(RUN if t % 2 == 0 else NOTHING)
        counts.append(len(game.fireballs))
    assert max(counts) == 2 and counts[:4] == [1, 1, 2, 2]


@pytest.mark.parametrize("mode", [SMALL, BIG])
def test_no_fireballs_without_fire_mode(mode):
    game = scene(mode)
    for t in range(6):
        game.tick(RUN if t % 2 == 0 else NOTHING)
    assert game.fireballs == []


def test_a_fireball_kill_gives_no_bonus():
    game = scene(FIRE, x=40.0)
    game.mario.can_shoot = True
    goomba = game.add_enemy(lv.GOOMBA, 110.0, FEET, facing=-1)
    rewards = [game.tick(RUN if t == 0 else NOTHING) for t in range(10)]
    assert not goomba.alive and rewards == [0] * 10
    assert game.fireballs == []  # the fireball died with the Goomba


def test_fireballs_bounce_and_burn_out_on_walls():
    game = scene(FIRE, x=40.0)
    game.mario.can_shoot = True
    game.cells[6, 9:13] = lv.TUBE
    game.tick(RUN)
    ys = []
    for _ in range(12):
        ys.append(game.fireballs[0].y if game.fireballs else None)
        game.tick(NOTHING)
    assert None in ys and game.fireballs == []


# --- blocks, coins and bonuses ---------------------------------------------------------


def head_bump(kind: int, mode: int = SMALL) -> tuple[MarioGame, int]:
    game = scene(mode, y=FEET)
    game.cells[10, 10 if mode != SMALL else 11] = kind
    reward = sum(game.tick(JUMP) for _ in range(2))
    return game, reward


@pytest.mark.parametrize(
    ("kind", "mode", "reward", "mode_after"),
    [
        (lv.QUESTION_COIN, SMALL, 16, SMALL),
        (lv.QUESTION_POWER, SMALL, 58, BIG),
        (lv.QUESTION_POWER, BIG, 64, FIRE),
        (lv.QUESTION_POWER, FIRE, 64, FIRE),
        (lv.BRICK_COIN, SMALL, 24 + 16, SMALL),
        (lv.BRICK_POWER, SMALL, 24 + 58, BIG),
        (lv.BRICK_POWER, BIG, 24 + 64, FIRE),
    ],
)
def test_bumped_blocks_give_what_they_hide(kind, mode, reward, mode_after):
    game, got = head_bump(kind, mode)
    assert got == reward and game.mario.mode == mode_after
    assert lv.USED_BLOCK in game.cells[10]
    assert game.mario.height == (12 if mode_after == SMALL else 24)


def test_plain_bricks_break_under_big_mario_only():
    game, reward = head_bump(lv.BRICK, SMALL)
    assert reward == 0 and game.cells[10, 11] == lv.BRICK
    game, reward = head_bump(lv.BRICK, BIG)
    assert reward == 0 and game.cells[10, 10] == lv.EMPTY


def test_a_used_block_gives_nothing_twice():
    game, _ = head_bump(lv.QUESTION_COIN)
    for _ in range(30):
        game.tick(NOTHING)
    assert sum(game.tick(JUMP) for _ in range(2)) == 0


def test_a_coin_is_picked_up_on_touch_for_16():
    game = scene(x=175.0)
    game.cells[11, 12] = lv.COIN
    assert game.tick(RIGHT) == 16 and game.cells[11, 12] == lv.EMPTY
    assert game.tick(RIGHT) == 0


def test_bonus_constants():
    assert (mario.STOMP_BONUS, mario.COIN_BONUS, mario.MUSHROOM_BONUS, mario.FLOWER_BONUS) == (10, 16, 58, 64)
    assert (mario.HIDDEN_BLOCK_BONUS, mario.HURT_PENALTY, mario.WIN_BONUS, mario.DEATH_PENALTY) == (
        24,
        -42,
        1024,
        -512,
    )


def test_passing_the_exit_column_wins_1024():
    game = scene(x=lv.EXIT_COLUMN * 16 - 0.3)
    assert game.tick(RIGHT) == 1024 and game.status == g.WON
    assert game.tick(RIGHT) == 0


def test_the_time_out_after_3000_ticks_is_a_death():
    assert mario.MAX_TICKS == 3000
    game = scene()
    rewards = [game.tick(NOTHING) for _ in range(2999)]
    assert rewards == [0] * 2999 and game.status == g.RUNNING
    assert game.tick(NOTHING) == -512
    assert game.status == g.DEAD and game.timed_out and game.ticks == 3000


# --- the state -------------------------------------------------------------------------

# (row offset i, column offset j) -> bit, as MARIO.md names them.
BIT_OF = {(-1, -1): 0, (1, -1): 1, (0, -1): 2, (-1, 1): 3, (1, 1): 4, (0, 1): 5, (-1, 0): 6, (1, 0): 7}


def enemy_scene(mode: int, offsets: list[tuple[int, int]]) -> MarioGame:
    """Mario's feet in cell (10, 12); one enemy per (i, j) offset from his window's centre."""
    game = scene(mode)
    centre_row = 12 if mode == SMALL else 11
    for i, j in offsets:
        game.add_enemy(lv.GOOMBA, (10 + j) * 16 + 8, (centre_row + i) * 16 + 8)
    return game


@pytest.mark.parametrize("mode", [SMALL, BIG, FIRE])
@pytest.mark.parametrize(("i", "j"), list(BIT_OF))
def test_close_enemy_bit_for_each_direction(mode, i, j):
    state = ob.observe(enemy_scene(mode, [(i, j)]))
    assert state[4] == 1 << BIT_OF[(i, j)] and state[5] == 0


@pytest.mark.parametrize("mode", [SMALL, BIG])
def test_big_marios_window_is_one_row_higher(mode):
    game = scene(mode)
    game.add_enemy(lv.GOOMBA, 11 * 16 + 8, 12 * 16 + 8)  # right, at his feet's row
    expected = 1 << BIT_OF[(0, 1)] if mode == SMALL else 1 << BIT_OF[(1, 1)]
    assert ob.observe(game)[4] == expected


@pytest.mark.parametrize("mode", [SMALL, BIG])
@pytest.mark.parametrize("reach", [2, 3])
def test_mid_range_enemy_bits_for_each_direction(mode, reach):
    for (i, j), bit in BIT_OF.items():
        state = ob.observe(enemy_scene(mode, [(i * reach, j * reach)]))
        assert (state[4], state[5]) == (0, 1 << bit)
    # Off the diagonals: (2, 1) is down-right, (-3, 0) is up.
    state = ob.observe(enemy_scene(mode, [(2, 1), (-3, 0)]))
    assert state[5] == (1 << BIT_OF[(1, 1)]) | (1 << BIT_OF[(-1, 0)])


def test_enemies_beyond_the_7_by_7_box_and_in_mario_s_cell_set_no_bits():
    state = ob.observe(enemy_scene(SMALL, [(4, 0), (0, -4), (0, 0)]))
    assert state[4] == state[5] == 0 and state[6] == 0


def test_all_eight_close_bits_together():
    assert ob.observe(enemy_scene(SMALL, list(BIT_OF)))[4] == 255


@pytest.mark.parametrize(
    ("rows", "kind", "bits"),
    [
        ([12], lv.BRICK, 1),
        ([11], lv.QUESTION_COIN, 2),
        ([10, 9], lv.TUBE, 4 | 8),
        ([12, 11, 10, 9], lv.USED_BLOCK, 15),
        ([8], lv.BRICK, 0),  # four rows up: out of reach
        ([12, 11], lv.HILL_TOP, 0),
        ([12], lv.GROUND, 0),
        ([12], lv.COIN, 0),
    ],
)
def test_obstacle_bits(rows, kind, bits):
    game = scene()
    for row in rows:
        game.cells[11, row] = kind
    assert ob.observe(game)[7] == bits


def test_obstacles_only_look_right():
    game = scene()
    game.cells[9, 12] = lv.BRICK
    assert ob.observe(game)[7] == 0


@pytest.mark.parametrize(
    ("dx", "dy", "expected"),
    [
        (26.0, -13.0, (12, 9)),
        (12.9, -12.9, (10, 10)),  # trunc toward zero
        (-12.9, 12.9, (10, 10)),
        (-13.0, 13.0, (9, 11)),
        (130.0, 0.0, (20, 10)),
        (-142.9, -142.9, (0, 0)),
        (143.0, 0.0, (21, 21)),
        (0.0, -143.0, (21, 21)),
    ],
)
def test_nearest_enemy_deltas(dx, dy, expected):
    game = scene()
    game.add_enemy(lv.GOOMBA, MID_X + dx, FEET + dy)
    assert ob.observe(game)[8:] == expected


def test_nearest_enemy_is_21_without_enemies_and_picks_the_nearest():
    game = scene()
    assert ob.observe(game)[8:] == (21, 21)
    game.add_enemy(lv.GOOMBA, MID_X + 100, FEET)
    game.add_enemy(lv.GOOMBA, MID_X - 30, FEET)
    assert ob.observe(game)[8:] == (8, 10)


@pytest.mark.parametrize("xdir", [0, 1, 2])
@pytest.mark.parametrize("ydir", [0, 1, 2])
def test_direction_is_xdir_plus_3_ydir(xdir, ydir):
    game = scene()
    game.prev_x = MID_X + (1, 0, -1)[xdir]
    game.prev_y = FEET + (1, 0, -1)[ydir]
    assert ob.observe(game)[3] == xdir + 3 * ydir


def test_direction_after_moves():
    game = scene()
    game.tick(NOTHING)
    assert ob.observe(game)[3] == 4  # still
    game.tick(RIGHT_JUMP)
    assert ob.observe(game)[3] == 2 + 3 * 0  # right and up
    for _ in range(8):
        game.tick(LEFT)
    assert ob.observe(game)[3] == 0 + 3 * 2  # left and down


def test_can_jump_on_ground_and_able_to_shoot_flags():
    game = scene(SMALL)
    game.tick(NOTHING)
    assert ob.observe(game)[:3] == (1, 1, 1)
    game.tick(RUN)  # RUN held: not able to shoot (fire mode is not checked)
    assert ob.observe(game)[:3] == (1, 1, 0)
    game.tick(JUMP)
    assert ob.observe(game)[:3] == (0, 0, 1)
    game = scene()
    game.tick(JUMP)
    game.tick(JUMP)
    assert ob.observe(game)[0] == 0
    for _ in range(30):
        game.tick(JUMP)
    assert ob.observe(game)[:2] == (0, 1)  # landed with JUMP held: cannot jump


# --- encoding --------------------------------------------------------------------------

states = st.tuples(*(st.integers(0, size - 1) for size in ob.RANGES))


@given(states)
def test_encode_decode_round_trip(state):
    key = ob.encode(state)
    assert 0 <= key < ob.N_STATES
    assert ob.decode(key) == state and ob.is_state(state)


def test_state_space_size():
    assert ob.N_STATES == 2 * 2 * 2 * 9 * 256 * 256 * 1 * 16 * 22 * 22
    assert math.isclose(ob.N_STATES, 3.65e10, rel_tol=0.01)
    assert math.isclose(ob.N_STATES * mario.N_ACTIONS, 4.4e11, rel_tol=0.01)
    assert ob.encode((0,) * 10) == 0 and ob.encode((1, 1, 1, 8, 255, 255, 0, 15, 21, 21)) == ob.N_STATES - 1


@pytest.mark.parametrize(
    "bad",
    [
        (0,) * 9,
        (0,) * 11,
        (2, 0, 0, 0, 0, 0, 0, 0, 0, 0),
        (0, 0, 0, 9, 0, 0, 0, 0, 0, 0),
        (0, 0, 0, 0, 0, 0, 1, 0, 0, 0),
        (0, 0, 0, 0, 0, 0, 0, 0, 22, 0),
        (0, 0, 0, 0, -1, 0, 0, 0, 0, 0),
        (False, 0, 0, 0, 0, 0, 0, 0, 0, 0),
        (0.0, 0, 0, 0, 0, 0, 0, 0, 0, 0),
        [0] * 10,
        None,
    ],
)
def test_is_state_rejects(bad):
    assert not ob.is_state(bad)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 999_999), st.lists(st.integers(0, 11), min_size=1, max_size=60))
def test_observed_states_are_valid(seed, actions):
    game = MarioGame(lv.generate_level(seed), seed % 3)
    assert ob.is_state(ob.observe(game))
    for action in actions:
        game.tick(action)
        assert ob.is_state(ob.observe(game))


# --- the environment -------------------------------------------------------------------


def test_reset_draws_the_level_seed_then_the_mode_and_nothing_else():
    env = MarioEnv()
    rng = FakeRng(0.123456, 0.5)
    _, info = env.reset(rng=rng)  # type: ignore[arg-type]
    assert rng.used == 2
    assert info["level_seed"] == 123456 and info["mode"] == "big"
    assert np.array_equal(env.game.cells, lv.generate_level(123456).cells)
    for t in range(300):  # the game draws nothing: FakeRng would fail
        _, _, done, _, _ = env.step(t % 12)
        if done:
            break
    assert rng.used == 2


@pytest.mark.parametrize(("u", "mode"), [(0.0, "small"), (0.34, "big"), (0.999, "fire")])
def test_reset_mode_draw(u, mode):
    env = MarioEnv()
    _, info = env.reset(rng=FakeRng(0.999999, u))  # type: ignore[arg-type]
    assert info["mode"] == mode and info["level_seed"] == 999_999


def trajectory(seed: int, n: int = 400) -> list[tuple]:
    env = MarioEnv()
    state, info = env.reset(seed=seed)
    actions = np.random.default_rng(99)
    out: list[tuple] = [(state, info["level_seed"], info["mode"])]
    for _ in range(n):
        state, reward, done, _, info = env.step(int(actions.integers(12)))
        out.append((state, reward, info["x"]))
        if done:
            break
    return out


def test_same_seed_same_trajectory():
    assert trajectory(5) == trajectory(5)
    assert trajectory(5) != trajectory(6)


@pytest.mark.parametrize("bad", [-1, 12, 1.5, "3", True, None])
def test_env_rejects_bad_actions(bad):
    env = MarioEnv()
    env.reset(seed=1)
    with pytest.raises(ValueError, match=r"action must be an int in 0 \.\. 11"):
        env.step(bad)


def test_step_after_the_end_raises():
    env = MarioEnv()
    env.reset(seed=1)
    env.game = scene(x=lv.EXIT_COLUMN * 16 - 0.3)
    _, reward, terminated, truncated, info = env.step(RIGHT)
    assert (reward, terminated, truncated, info["win"], info["score"]) == (1024.0, True, False, True, 1024)
    with pytest.raises(RuntimeError):
        env.step(RIGHT)


def test_random_play_ends_every_episode():
    env = MarioEnv()
    rng = np.random.default_rng(3)
    for _ in range(3):
        env.reset(rng=rng)
        for _ in range(mario.MAX_TICKS):
            _, _, terminated, truncated, info = env.step(int(rng.integers(12)))
            if terminated or truncated:
                break
        assert terminated and (info["win"] or info["death"])
        assert info["ticks"] <= mario.MAX_TICKS


def test_a_quick_death_scores_about_minus_500():
    env = MarioEnv()
    env.reset(seed=2)
    env.game, _ = goomba_scene(SMALL, mario_x=MID_X - 40)
    for _ in range(50):
        _, _, terminated, _, info = env.step(RIGHT)
        if terminated:
            break
    assert info["death"] and not info["timeout"] and info["score"] == -512


# --- enemy activation and tube flowers -------------------------------------------------


def spawn_scene(spawns: list[tuple[int, int, int]]) -> MarioGame:
    flat = MarioGame.flat(FLOOR)
    level = lv.Level(flat.cells, np.array(spawns, dtype=np.int16).reshape(-1, 3), [], FLOOR)
    return MarioGame(level, SMALL)


def test_enemies_activate_as_the_view_reaches_them_and_go_for_good_out_of_view():
    game = spawn_scene([(lv.GOOMBA, 30, 12)])
    game.place_mario(300.0, FEET)  # view 140 .. 460: column 30 is two cells beyond its right edge
    game.tick(NOTHING)
    assert game.enemies == [] and game.spawn_state[0] == g.DORMANT
    game.place_mario(310.0, FEET)  # view 150 .. 470: column 29 is the last in view, 30 the slack
    game.tick(NOTHING)
    (goomba,) = game.enemies
    assert goomba.facing == -1 and goomba.x == pytest.approx(30 * 16 + 8 - 1.75)
    assert game.spawn_state[0] == g.ACTIVE
    game.place_mario(1200.0, FEET)  # the Goomba is far left of the view
    game.tick(NOTHING)
    assert game.enemies == [] and game.spawn_state[0] == g.GONE
    game.place_mario(310.0, FEET)
    game.tick(NOTHING)
    assert game.enemies == []  # no respawn


def test_a_flower_rises_from_its_tube_unless_mario_is_close():
    game = spawn_scene([(lv.FLOWER, 20, 10)])
    game.cells[20:22, 10:13] = lv.TUBE
    game.place_mario(200.0, FEET)
    ys = []
    for _ in range(120):
        game.tick(NOTHING)
        ys.append(game.enemies[0].y)
    hidden, out = 10 * 16 + g.FLOWER_RISE, 10 * 16
    assert ys[0] == hidden and min(ys) == out and ys[-1] == hidden
    assert ys.count(out) > g.FLOWER_SHOW
    game = spawn_scene([(lv.FLOWER, 20, 10)])
    game.cells[20:22, 10:13] = lv.TUBE
    game.place_mario(20 * 16 + 16 - 20, 10 * 16 - 1)  # on the tube, near the flower
    for _ in range(120):
        game.tick(NOTHING)
    assert game.enemies[0].y == hidden and game.status == g.RUNNING


def test_a_bumped_block_collects_the_coin_on_it_and_knocks_out_enemies_on_it():
    game = scene()
    game.cells[10, 11] = lv.QUESTION_COIN
    game.cells[10, 10] = lv.COIN
    goomba = game.add_enemy(lv.GOOMBA, MID_X, 11 * 16 - 1.0, facing=0)
    assert sum(game.tick(JUMP) for _ in range(2)) == 16 + 16
    assert not goomba.alive and game.cells[10, 10] == lv.EMPTY

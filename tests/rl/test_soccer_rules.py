"""The soccer rules of STUDY.md section 2, checked on the plain-Python engine."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.rl.domains import soccer
from app.rl.domains.soccer import (
    DOWN,
    GOAL_ROWS,
    HEIGHT,
    LEFT,
    MAX_MOVES,
    N_STATES,
    RIGHT,
    STAY,
    UP,
    WIDTH,
    Field,
    SoccerEnv,
)
from tests.fixtures.rng import FakeRng

coord = st.integers(0, WIDTH - 1)
action = st.sampled_from(soccer.ACTIONS)


@st.composite
def states(draw, distinct: bool = True):
    me = (draw(coord), draw(coord))
    opp = (draw(coord), draw(coord))
    if distinct:
        opp = draw(st.tuples(coord, coord).filter(lambda c: c != me))
    return (*me, *opp, draw(st.integers(0, 1)))


all_states = st.builds(lambda x: soccer.decode(x), st.integers(0, N_STATES - 1))


def field_of(state) -> Field:
    return Field(*state)


def env_at(state, rng: FakeRng, moves: int = 0) -> SoccerEnv:
    env = SoccerEnv()
    env.reset(seed=0)
    env.field = Field(*state)
    env.moves = moves
    env.rng = rng  # type: ignore[assignment]
    return env


# --- moves -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("pos", "move"),
    [
        ((0, 2), LEFT),
        ((3, 0), UP),
        ((5, 7), DOWN),
        ((7, 0), RIGHT),
        ((7, 5), RIGHT),
        ((0, 0), UP),
        ((0, 0), LEFT),
        ((7, 7), DOWN),
    ],
)
@pytest.mark.parametrize("ball", [0, 1])
def test_learner_move_off_the_field_is_ignored(pos, move, ball):
    field = Field(*pos, 4, 4 if pos != (4, 4) else 5, ball)
    before = field.state()
    assert soccer.move_learner(field, move) == 0
    assert field.state() == before


@pytest.mark.parametrize(
    ("pos", "move"),
    [((0, 2), LEFT), ((3, 0), UP), ((5, 7), DOWN), ((7, 3), RIGHT), ((7, 0), RIGHT), ((0, 6), LEFT)],
)
@pytest.mark.parametrize("ball", [0, 1])
def test_opponent_move_off_the_field_is_ignored(pos, move, ball):
    field = Field(4, 4, *pos, ball)
    before = field.state()
    assert soccer.move_opponent(field, move) == 0
    assert field.state() == before


@given(states(), action)
def test_learner_move_follows_the_rules(state, a):
    field = field_of(state)
    me_x, me_y, opp_x, opp_y, ball = state
    reward = soccer.move_learner(field, a)
    dx, dy = soccer.DELTAS[a]
    x, y = me_x + dx, me_y + dy
    if a == RIGHT and ball == 1 and me_x == WIDTH - 1 and me_y in GOAL_ROWS:
        assert reward == 1
        return
    assert reward == 0
    if a == STAY or not (0 <= x < WIDTH and 0 <= y < HEIGHT):
        assert field.state() == state
    elif (x, y) == (opp_x, opp_y):
        # The move does not happen; the ball is the opponent's afterwards.
        assert field.state() == (me_x, me_y, opp_x, opp_y, 0)
    else:
        assert field.state() == (x, y, opp_x, opp_y, ball)


@given(states(), action)
def test_opponent_move_follows_the_rules(state, a):
    field = field_of(state)
    me_x, me_y, opp_x, opp_y, ball = state
    reward = soccer.move_opponent(field, a)
    dx, dy = soccer.DELTAS[a]
    x, y = opp_x + dx, opp_y + dy
    if a == LEFT and ball == 0 and opp_x == 0 and opp_y in GOAL_ROWS:
        assert reward == -1
        return
    assert reward == 0
    if a == STAY or not (0 <= x < WIDTH and 0 <= y < HEIGHT):
        assert field.state() == state
    elif (x, y) == (me_x, me_y):
        assert field.state() == (me_x, me_y, opp_x, opp_y, 1)
    else:
        assert field.state() == (me_x, me_y, x, y, ball)


def test_bumping_passes_the_ball_from_the_mover():
    # Learner with the ball bumps into the opponent: it stays, the ball passes.
    field = Field(3, 3, 4, 3, 1)
    assert soccer.move_learner(field, RIGHT) == 0
    assert field.state() == (3, 3, 4, 3, 0)
    # Opponent with the ball bumps into the learner.
    field = Field(3, 3, 3, 4, 0)
    assert soccer.move_opponent(field, UP) == 0
    assert field.state() == (3, 3, 3, 4, 1)
    # A mover without the ball bumping leaves the ball where it was.
    field = Field(3, 3, 4, 3, 0)
    assert soccer.move_learner(field, RIGHT) == 0
    assert field.state() == (3, 3, 4, 3, 0)
    field = Field(3, 3, 3, 4, 1)
    assert soccer.move_opponent(field, UP) == 0
    assert field.state() == (3, 3, 3, 4, 1)


@given(states(), action)
def test_players_never_share_a_cell(state, a):
    field = field_of(state)
    soccer.move_learner(field, a)
    assert (field.me_x, field.me_y) != (field.opp_x, field.opp_y)
    soccer.move_opponent(field, a)
    assert (field.me_x, field.me_y) != (field.opp_x, field.opp_y)


# --- goals -----------------------------------------------------------------------------


@given(states(), action)
def test_only_the_carrier_in_front_of_the_right_goal_moving_right_scores(state, a):
    me_x, me_y, _, _, ball = state
    scores = a == RIGHT and ball == 1 and me_x == 7 and me_y in (3, 4)
    assert soccer.move_learner(field_of(state), a) == (1 if scores else 0)


@given(states(), action)
def test_only_the_carrier_in_front_of_the_left_goal_moving_left_scores(state, a):
    _, _, opp_x, opp_y, ball = state
    scores = a == LEFT and ball == 0 and opp_x == 0 and opp_y in (3, 4)
    assert soccer.move_opponent(field_of(state), a) == (-1 if scores else 0)


@pytest.mark.parametrize(
    ("state", "move"),
    [
        ((7, 2, 0, 0, 1), RIGHT),
        ((7, 5, 0, 0, 1), RIGHT),
        ((7, 3, 0, 0, 0), RIGHT),
        ((6, 3, 0, 0, 1), RIGHT),
        ((7, 3, 0, 0, 1), STAY),
        ((7, 4, 0, 0, 1), UP),
    ],
)
def test_near_misses_do_not_score(state, move):
    assert soccer.move_learner(field_of(state), move) == 0


def test_goals_through_the_environment_end_the_game():
    # Learner carries the ball at (7, 3); the opponent (chasing, far away) moves UP.
    env = env_at((7, 3, 2, 6, 1), FakeRng(0.1))  # order coin < 0.5: learner first
    _, reward, terminated, truncated, info = env.step(RIGHT)
    assert (reward, terminated, truncated) == (1.0, True, False)
    assert info["opponent"] == UP
    # The opponent carries the ball at (0, 4), its goal row draw picks row 4 -> LEFT.
    env = env_at((5, 0, 0, 4, 0), FakeRng(0.9, 0.9))  # row 4, then opponent first
    _, reward, terminated, truncated, info = env.step(STAY)
    assert info["opponent"] == LEFT
    assert (reward, terminated, truncated) == (-1.0, True, False)


def test_first_movers_goal_ends_the_turn():
    # Learner scores first: the chasing opponent's move (UP) never runs.
    env = env_at((7, 3, 2, 6, 1), FakeRng(0.1))
    state, reward, terminated, _, info = env.step(RIGHT)
    assert info["opponent"] == UP
    assert reward == 1.0 and terminated
    assert state == (7, 3, 2, 6, 1)
    # Opponent first: it moves, then the learner scores.
    env = env_at((7, 3, 2, 6, 1), FakeRng(0.9))
    state, reward, terminated, _, _ = env.step(RIGHT)
    assert reward == 1.0 and terminated
    assert state == (7, 3, 2, 5, 1)
    # Opponent scores first: the learner's move (UP) does not happen.
    field = Field(1, 3, 0, 3, 0)
    assert soccer.play_turn(field, UP, LEFT, learner_first=False) == -1
    assert field.state() == (1, 3, 0, 3, 0)
    # Learner first: its move happens, then the opponent scores.
    field = Field(1, 3, 0, 3, 0)
    assert soccer.play_turn(field, UP, LEFT, learner_first=True) == -1
    assert field.state() == (1, 2, 0, 3, 0)


def test_order_decides_the_turn():
    # The learner carries the ball into the opponent standing in front of the left goal.
    # Learner first: the ball passes, then the opponent walks into its goal.
    field = Field(1, 3, 0, 3, 1)
    assert soccer.play_turn(field, LEFT, LEFT, learner_first=True) == -1
    # Opponent first: its LEFT without the ball is off the field; then the ball passes.
    field = Field(1, 3, 0, 3, 1)
    assert soccer.play_turn(field, LEFT, LEFT, learner_first=False) == 0
    assert field.state() == (1, 3, 0, 3, 0)


def test_a_chaser_bumping_into_the_carrier_does_not_take_the_ball():
    # Only the mover's ball passes: the opponent without the ball bumping changes nothing.
    env = env_at((7, 3, 7, 4, 1), FakeRng(0.9))  # opponent (chasing UP) first
    state, reward, terminated, _, info = env.step(RIGHT)
    assert info["opponent"] == UP
    assert reward == 1.0 and terminated
    assert state == (7, 3, 7, 4, 1)


def test_draw_after_81_moves():
    assert MAX_MOVES == 81
    env = SoccerEnv()
    rng = np.random.default_rng(5)
    draws = 0
    for _ in range(20):
        env.reset(rng=rng)
        for move in range(1, 200):
            _, reward, terminated, truncated, _ = env.step(STAY)
            assert not (terminated and truncated)
            if terminated:
                assert reward != 0 and move <= 81
                break
            assert reward == 0.0
            if truncated:
                assert move == 81
                draws += 1
                break
            assert move < 81
    assert draws > 0


def test_env_rejects_bad_actions():
    env = SoccerEnv()
    env.reset(seed=1)
    with pytest.raises(ValueError):
        env.step(5)


# --- start -----------------------------------------------------------------------------


def test_start_positions():
    env = SoccerEnv()
    rng = np.random.default_rng(11)
    for _ in range(20):
        state, _ = env.reset(rng=rng)
        assert state[:4] == (1, 4, 6, 3)
        assert env.moves == 0
    assert soccer.LEARNER_START == (1, 4) and soccer.OPPONENT_START == (6, 3)


def test_ball_coin_is_fair():
    env = SoccerEnv()
    rng = np.random.default_rng(2024)
    n = 10_000
    learner_has_ball = sum(env.reset(rng=rng)[0][4] for _ in range(n))
    # sd of the fraction is 0.005; 5 sd either side.
    assert abs(learner_has_ball / n - 0.5) < 0.025


def test_reset_with_seed_is_reproducible():
    env = SoccerEnv()
    a = [env.reset(seed=s)[0] for s in range(30)]
    b = [env.reset(seed=s)[0] for s in range(30)]
    assert a == b
    assert len({s[4] for s in a}) == 2


# --- opponent --------------------------------------------------------------------------


@given(states(), st.floats(0.0, 0.999999))
def test_opponent_policy(state, u):
    me_x, me_y, opp_x, opp_y, ball = state
    rng = FakeRng(u)
    move = soccer.opponent_action(state, rng)  # type: ignore[arg-type]
    assert move != STAY
    if ball == 0:
        # Attack: one draw for the goal row, vertical toward it first, then LEFT.
        assert rng.used == 1
        row = GOAL_ROWS[int(u * 2)]
        expected = UP if row < opp_y else DOWN if row > opp_y else LEFT
    else:
        # Chase: no draw, vertical first, then horizontal.
        assert rng.used == 0
        vertical = UP if me_y < opp_y else DOWN
        horizontal = RIGHT if me_x > opp_x else LEFT
        expected = vertical if me_y != opp_y else horizontal
    assert move == expected


def test_opponent_attack_examples():
    # Row 0 with the ball: goes DOWN whatever row it picked.
    assert soccer.opponent_action((5, 5, 4, 0, 0), FakeRng(0.2)) == DOWN  # type: ignore[arg-type]
    # In row 3, picking row 3 -> LEFT; picking row 4 -> DOWN.
    assert soccer.opponent_action((5, 5, 4, 3, 0), FakeRng(0.2)) == LEFT  # type: ignore[arg-type]
    assert soccer.opponent_action((5, 5, 4, 3, 0), FakeRng(0.7)) == DOWN  # type: ignore[arg-type]
    # In row 4, picking row 3 -> UP.
    assert soccer.opponent_action((5, 5, 4, 4, 0), FakeRng(0.2)) == UP  # type: ignore[arg-type]
    # Attacking even straight into the learner (the study's code does not avoid it).
    assert soccer.opponent_action((3, 3, 4, 3, 0), FakeRng(0.2)) == LEFT  # type: ignore[arg-type]


def test_opponent_chase_examples():
    assert soccer.opponent_action((2, 1, 5, 6, 1), FakeRng()) == UP  # type: ignore[arg-type]
    assert soccer.opponent_action((2, 7, 5, 6, 1), FakeRng()) == DOWN  # type: ignore[arg-type]
    assert soccer.opponent_action((2, 6, 5, 6, 1), FakeRng()) == LEFT  # type: ignore[arg-type]
    assert soccer.opponent_action((7, 6, 5, 6, 1), FakeRng()) == RIGHT  # type: ignore[arg-type]


def test_opponent_avoiding_collisions_turns_aside():
    # Attacking LEFT into the learner (goal row 3 reached): turns aside, DOWN.
    state = (3, 3, 4, 3, 0)
    assert soccer.opponent_action(state, FakeRng(0.2), avoid_collisions=True) == DOWN  # type: ignore[arg-type]
    # Vertical move into the learner: turns LEFT instead.
    state = (4, 2, 4, 1, 0)
    assert soccer.opponent_action(state, FakeRng(0.2), avoid_collisions=True) == LEFT  # type: ignore[arg-type]
    # Nothing free: stays.
    state = (0, 2, 0, 1, 0)
    assert soccer.opponent_action(state, FakeRng(0.2), avoid_collisions=True) == STAY  # type: ignore[arg-type]
    # No collision ahead: the plain move.
    state = (6, 6, 4, 1, 0)
    assert soccer.opponent_action(state, FakeRng(0.2), avoid_collisions=True) == DOWN  # type: ignore[arg-type]


@given(states(), st.floats(0.0, 0.999999))
def test_opponent_avoiding_collisions_never_bumps_when_attacking(state, u):
    if state[4] == 1:
        return
    move = soccer.opponent_action(state, FakeRng(u), avoid_collisions=True)  # type: ignore[arg-type]
    dx, dy = soccer.DELTAS[move]
    if move != STAY:
        assert (state[2] + dx, state[3] + dy) != (state[0], state[1])


# --- encoding --------------------------------------------------------------------------


@given(states(distinct=False))
def test_encode_decode_round_trip(state):
    index = soccer.encode(state)
    assert 0 <= index < N_STATES
    assert soccer.decode(index) == state
    assert soccer.is_state(state)


def test_encode_is_a_bijection():
    decoded = [soccer.decode(i) for i in range(N_STATES)]
    assert len(set(decoded)) == N_STATES == 8 * 8 * 8 * 8 * 2
    assert all(soccer.is_state(s) for s in decoded)
    assert [soccer.encode(s) for s in decoded] == list(range(N_STATES))


@pytest.mark.parametrize(
    "bad",
    [
        (8, 0, 0, 0, 0),
        (0, -1, 0, 0, 0),
        (0, 0, 0, 0, 2),
        (0, 0, 0, 0),
        (0, 0, 0, 0, 0, 0),
        [0, 0, 0, 0, 0],
        (0.0, 0, 0, 0, 0),
        (True, 0, 0, 0, 0),
        "abcde",
        None,
    ],
)
def test_is_state_rejects(bad):
    assert not soccer.is_state(bad)


def test_is_state_accepts_numpy_ints():
    assert soccer.is_state(tuple(np.int64(v) for v in (1, 2, 3, 4, 1)))


# --- symmetries ------------------------------------------------------------------------


@given(all_states)
def test_mirror_is_an_involution(state):
    mirrored = soccer.mirror(state)
    assert soccer.is_state(mirrored)
    assert soccer.mirror(mirrored) == state
    assert mirrored[0] == state[0] and mirrored[2] == state[2] and mirrored[4] == state[4]
    assert mirrored[1] == 7 - state[1] and mirrored[3] == 7 - state[3]


def test_mirror_action_table():
    assert [soccer.mirror_action(a) for a in soccer.ACTIONS] == [DOWN, UP, LEFT, RIGHT, STAY]
    assert all(soccer.mirror_action(soccer.mirror_action(a)) == a for a in soccer.ACTIONS)


@given(states(), action)
def test_mirror_action_is_consistent_with_the_moves(state, a):
    field = field_of(state)
    mirrored = field_of(soccer.mirror(state))
    r1 = soccer.move_learner(field, a)
    r2 = soccer.move_learner(mirrored, soccer.mirror_action(a))
    assert r1 == r2
    assert soccer.mirror(field.state()) == mirrored.state()
    field = field_of(state)
    mirrored = field_of(soccer.mirror(state))
    r1 = soccer.move_opponent(field, a)
    r2 = soccer.move_opponent(mirrored, soccer.mirror_action(a))
    assert r1 == r2
    assert soccer.mirror(field.state()) == mirrored.state()


@given(states())
def test_opponent_policy_is_mirror_symmetric(state):
    # Goal row 3 in a state is goal row 4 in its mirror.
    move = soccer.opponent_action(state, FakeRng(0.25))  # type: ignore[arg-type]
    mirrored = soccer.opponent_action(soccer.mirror(state), FakeRng(0.75))  # type: ignore[arg-type]
    assert mirrored == soccer.mirror_action(move)


@given(all_states, st.integers(-8, 8), st.integers(-8, 8))
def test_shift(state, dx, dy):
    moved = soccer.shift(state, dx, dy)
    inside = all(0 <= v < 8 for v in (state[0] + dx, state[1] + dy, state[2] + dx, state[3] + dy))
    if not inside:
        assert moved is None
        return
    assert moved is not None and soccer.is_state(moved)
    assert moved == (state[0] + dx, state[1] + dy, state[2] + dx, state[3] + dy, state[4])
    # The relative position and the ball are kept; shifting back returns the state.
    assert moved[2] - moved[0] == state[2] - state[0]
    assert moved[3] - moved[1] == state[3] - state[1]
    assert soccer.shift(moved, -dx, -dy) == state


@given(all_states)
def test_shift_by_zero_is_identity(state):
    assert soccer.shift(state, 0, 0) == state


def test_shift_examples():
    assert soccer.shift((0, 0, 7, 7, 1), 1, 0) is None
    assert soccer.shift((0, 0, 6, 6, 1), 1, 1) == (1, 1, 7, 7, 1)
    assert soccer.shift((3, 3, 4, 4, 0), -3, -3) == (0, 0, 1, 1, 0)
    assert soccer.shift((3, 3, 4, 4, 0), -4, 0) is None


# --- potential -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("state", "goal_row", "value"),
    [
        ((7, 3, 0, 0, 1), None, 1.0),  # next to the goal cell (8, 3)
        ((7, 4, 0, 0, 1), None, 1.0),
        ((7, 4, 0, 0, 1), 3, 1 / 2),
        ((7, 3, 0, 0, 1), 4, 1 / 2),
        ((0, 0, 5, 5, 1), None, 1 / 11),  # 8 columns + 3 rows to (8, 3)
        ((0, 7, 5, 5, 1), None, 1 / 11),  # 8 columns + 3 rows to (8, 4)
        ((0, 7, 5, 5, 1), 3, 1 / 12),
        ((1, 4, 6, 3, 1), None, 1 / 7),
        ((5, 7, 0, 0, 1), None, 1 / 6),
        ((1, 4, 6, 3, 0), None, -6 / 15),  # without the ball: -Manhattan / 15
        ((0, 0, 7, 7, 0), None, -14 / 15),
        ((3, 3, 3, 4, 0), None, -1 / 15),
        ((3, 3, 3, 4, 0), 3, -1 / 15),  # the goal row does not matter without the ball
    ],
)
def test_potential(state, goal_row, value):
    assert soccer.potential(state, goal_row) == pytest.approx(value, rel=1e-15)


@given(all_states)
def test_potential_ranges(state):
    value = soccer.potential(state)
    if state[4]:
        assert 1 / 11 <= value <= 1.0
    else:
        assert -14 / 15 <= value <= 0.0

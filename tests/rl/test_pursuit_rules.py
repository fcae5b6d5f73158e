"""The pursuit rules of STUDY.md section 3.1, checked on the plain-Python engine."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.rl.domains import pursuit
from app.rl.domains.pursuit import (
    DOWN,
    LEFT,
    MAX_ITERATIONS,
    N_STATES,
    RIGHT,
    SIZE,
    STAY,
    UP,
    PursuitEnv,
)
from tests.fixtures.rng import FakeRng


# The prey's random action a: a first draw below 0.2, then (a + 0.5) / 5.
def prey_does(action: int) -> tuple[float, float]:
    return (0.1, (action + 0.5) / 5)


cell = st.tuples(st.integers(0, SIZE - 1), st.integers(0, SIZE - 1))
three_cells = st.lists(cell, min_size=3, max_size=3, unique=True)
delta = st.integers(-(SIZE - 1), SIZE - 1)
states = st.tuples(delta, delta, delta, delta)
action = st.sampled_from(pursuit.ACTIONS)


def env_at(prey, p1, p2, rng) -> PursuitEnv:
    env = PursuitEnv()
    env.reset(seed=0)
    env.prey, env.predators = prey, [p1, p2]
    env.rng = rng
    return env


# --- bounds and moves ------------------------------------------------------------------


@given(cell, action)
def test_moved_stays_in_bounds(c, a):
    dx, dy = pursuit.DELTAS[a]
    target = (c[0] + dx, c[1] + dy)
    result = pursuit.moved(c, a)
    assert pursuit.in_bounds(*result)
    assert result == (target if pursuit.in_bounds(*target) else c)


@pytest.mark.parametrize(
    ("c", "a"), [((0, 5), LEFT), ((19, 5), RIGHT), ((5, 0), UP), ((5, 19), DOWN), ((0, 0), UP)]
)
def test_predator_moves_off_the_grid_are_ignored(c, a):
    env = env_at((10, 10), c, (12, 12), FakeRng(*prey_does(STAY)))
    env.step((a, STAY))
    assert env.predators[0] == c
    env = env_at((10, 10), (12, 12), c, FakeRng(*prey_does(STAY)))
    env.step((STAY, a))
    assert env.predators[1] == c


@pytest.mark.parametrize(("c", "a"), [((0, 5), LEFT), ((19, 5), RIGHT), ((5, 0), UP)])
def test_prey_moves_off_the_grid_are_ignored(c, a):
    env = env_at(c, (12, 12), (14, 14), FakeRng(*prey_does(a)))
    env.step((STAY, STAY))
    assert env.prey == c


def test_actions_move_as_documented():
    assert pursuit.moved((5, 5), UP) == (5, 4)
    assert pursuit.moved((5, 5), DOWN) == (5, 6)
    assert pursuit.moved((5, 5), LEFT) == (4, 5)
    assert pursuit.moved((5, 5), RIGHT) == (6, 5)
    assert pursuit.moved((5, 5), STAY) == (5, 5)


# --- order of moves --------------------------------------------------------------------


def test_prey_moves_before_predator_1():
    # Predator 1 steps onto the prey's cell: a capture only if the prey stayed.
    env = env_at((5, 5), (4, 5), (15, 15), FakeRng(*prey_does(STAY)))
    _, reward, terminated, _, info = env.step((RIGHT, STAY))
    assert (reward, terminated, info["captured_by"]) == (1.0, True, 1)
    env = env_at((5, 5), (4, 5), (15, 15), FakeRng(*prey_does(RIGHT)))
    _, reward, terminated, _, info = env.step((RIGHT, STAY))
    assert (reward, terminated, info["captured_by"]) == (0.0, False, 0)
    assert env.prey == (6, 5) and env.predators[0] == (5, 5)


def test_predator_1_moves_before_predator_2():
    # Predator 1 cannot enter predator 2's cell even if predator 2 then leaves it.
    env = env_at((10, 10), (3, 3), (4, 3), FakeRng(*prey_does(STAY)))
    env.step((RIGHT, RIGHT))
    assert env.predators == [(3, 3), (5, 3)]
    # Predator 2 may enter the cell predator 1 has just left.
    env = env_at((10, 10), (3, 3), (2, 3), FakeRng(*prey_does(STAY)))
    env.step((RIGHT, RIGHT))
    assert env.predators == [(4, 3), (3, 3)]
    # Predator 2 cannot enter the cell predator 1 has just taken.
    env = env_at((10, 10), (3, 3), (5, 3), FakeRng(*prey_does(STAY)))
    env.step((RIGHT, LEFT))
    assert env.predators == [(4, 3), (5, 3)]


def test_prey_moves_before_the_predators_block_it():
    # The prey is blocked by where the predators are before they move.
    env = env_at((5, 5), (6, 5), (15, 15), FakeRng(*prey_does(RIGHT)))
    env.step((DOWN, STAY))
    assert env.prey == (5, 5) and env.predators[0] == (6, 6)


def test_capture_by_predator_1_ends_the_iteration():
    # Both could catch the prey; predator 1 does, and predator 2 does not move.
    env = env_at((5, 5), (4, 5), (5, 6), FakeRng(*prey_does(STAY)))
    obs, reward, terminated, truncated, info = env.step((RIGHT, UP))
    assert (reward, terminated, truncated, info["captured_by"]) == (1.0, True, False, 1)
    assert env.predators == [(5, 5), (5, 6)]
    assert obs[0] == pursuit.observe((5, 5), (5, 6), (5, 5))
    # Predator 2 moving away would not have moved either.
    env = env_at((5, 5), (4, 5), (5, 6), FakeRng(*prey_does(STAY)))
    env.step((RIGHT, DOWN))
    assert env.predators == [(5, 5), (5, 6)]


def test_capture_by_predator_2():
    env = env_at((5, 5), (4, 4), (5, 6), FakeRng(*prey_does(STAY)))
    _, reward, terminated, _, info = env.step((UP, UP))
    assert (reward, terminated, info["captured_by"]) == (1.0, True, 2)
    assert env.predators == [(4, 3), (5, 5)]


def test_blocked_moves_onto_occupied_cells():
    # Predator onto predator: cancelled.
    env = env_at((10, 10), (3, 3), (3, 4), FakeRng(*prey_does(STAY)))
    _, reward, _, _, _ = env.step((DOWN, UP))
    assert env.predators == [(3, 3), (3, 4)] and reward == 0.0
    # Prey onto either predator: cancelled.
    for a, p in ((UP, (7, 6)), (DOWN, (7, 8)), (LEFT, (6, 7)), (RIGHT, (8, 7))):
        env = env_at((7, 7), p, (15, 15), FakeRng(*prey_does(a)))
        env.step((STAY, STAY))
        assert env.prey == (7, 7)
        env = env_at((7, 7), (15, 15), p, FakeRng(*prey_does(a)))
        env.step((STAY, STAY))
        assert env.prey == (7, 7)


@st.composite
def crowded(draw):
    """Prey and predators on neighbouring cells, so blocking happens often."""
    prey = draw(cell)
    near = st.tuples(st.integers(-1, 1), st.integers(-1, 1)).map(
        lambda d: (min(max(prey[0] + d[0], 0), SIZE - 1), min(max(prey[1] + d[1], 0), SIZE - 1))
    )
    p1 = draw(near.filter(lambda c: c != prey))
    p2 = draw(near.filter(lambda c: c not in (prey, p1)))
    return [prey, p1, p2]


@given(three_cells | crowded(), action)
def test_prey_target(cells, a):
    prey, p1, p2 = cells
    target = pursuit.prey_target(prey, a, p1, p2)
    moved = pursuit.moved(prey, a)
    assert target == (prey if moved in (p1, p2) else moved)


@given(three_cells | crowded(), action, action, st.floats(0, 0.999))
def test_step_invariants(cells, a1, a2, u):
    env = env_at(*cells, FakeRng(0.5, u))  # the prey flees
    _, reward, terminated, _, info = env.step((a1, a2))
    positions = [env.prey, *env.predators]
    assert all(pursuit.in_bounds(*c) for c in positions)
    if terminated:
        assert reward == 1.0
        catcher = env.predators[info["captured_by"] - 1]
        assert catcher == env.prey
    else:
        assert reward == 0.0 and info["captured_by"] == 0
        assert len(set(positions)) == 3
    # Everyone moved at most one step.
    for before, after in zip(cells, positions, strict=True):
        assert abs(before[0] - after[0]) + abs(before[1] - after[1]) <= 1


# --- the prey --------------------------------------------------------------------------


def distance_sum(c, p1, p2) -> float:
    return math.hypot(c[0] - p1[0], c[1] - p1[1]) + math.hypot(c[0] - p2[0], c[1] - p2[1])


def test_prey_greedy_choice_is_the_brute_force_maximum():
    gen = np.random.default_rng(7)
    ties_seen = 0
    for _ in range(1500):
        flat = gen.choice(SIZE * SIZE, size=3, replace=False)
        prey, p1, p2 = [(int(i) % SIZE, int(i) // SIZE) for i in flat]
        if gen.random() < 0.5:  # crowd them so blocking and walls matter
            p1 = (
                min(max(prey[0] + int(gen.integers(-2, 3)), 0), SIZE - 1),
                min(max(prey[1] + int(gen.integers(-2, 3)), 0), SIZE - 1),
            )
            if p1 in (prey, p2):
                continue
        if gen.random() < 0.4:  # predators symmetric about the prey: exact ties
            p2 = (2 * prey[0] - p1[0], 2 * prey[1] - p1[1])
            if not pursuit.in_bounds(*p2) or p2 in (prey, p1):
                continue
        values = {a: distance_sum(pursuit.prey_target(prey, a, p1, p2), p1, p2) for a in pursuit.ACTIONS}
        best = max(values.values())
        maxima = {a for a, v in values.items() if v >= best - 1e-9}
        chosen = set()
        for u in np.linspace(0.0, 0.999, 21):
            rng = FakeRng(0.5, u)
            a = pursuit.prey_action(prey, p1, p2, rng)  # type: ignore[arg-type]
            assert rng.used == 2
            assert values[a] >= best - 1e-9
            chosen.add(a)
        assert chosen == maxima
        ties_seen += len(maxima) > 1
    assert ties_seen > 100


def test_prey_flees_in_a_known_case():
    # Predators to the left: the prey runs RIGHT.
    rng = FakeRng(0.5, 0.0)
    assert pursuit.prey_action((10, 10), (8, 10), (9, 9), rng) == RIGHT  # type: ignore[arg-type]
    # Cornered at (0, 0) by predators at (1, 0) and (0, 1): nothing beats staying.
    prey_stays = {
        pursuit.prey_action((0, 0), (1, 0), (0, 1), FakeRng(0.5, u))  # type: ignore[arg-type]
        for u in (0.0, 0.3, 0.6, 0.9)
    }
    assert {pursuit.prey_target((0, 0), a, (1, 0), (0, 1)) for a in prey_stays} == {(0, 0)}


def test_prey_acts_at_random_with_probability_0_2():
    # Below 0.2: the second draw picks the action uniformly.
    for a in pursuit.ACTIONS:
        rng = FakeRng(*prey_does(a))
        assert pursuit.prey_action((10, 10), (8, 10), (9, 9), rng) == a  # type: ignore[arg-type]
    # At or above 0.2: flees.
    assert pursuit.prey_action((10, 10), (8, 10), (9, 9), FakeRng(0.2, 0.0)) == RIGHT  # type: ignore[arg-type]
    gen = np.random.default_rng(3)
    n = 20_000
    toward = sum(pursuit.prey_action((10, 10), (8, 10), (9, 9), gen) == LEFT for _ in range(n))
    # LEFT (toward the predators) only as a random move: p = 0.2 / 5 = 0.04.
    assert abs(toward / n - 0.04) < 0.008


# --- episode end -----------------------------------------------------------------------


def test_5000_iterations_truncate():
    assert MAX_ITERATIONS == 5000
    env = PursuitEnv()
    env.reset(seed=4)
    for i in range(1, MAX_ITERATIONS + 1):
        _, reward, terminated, truncated, _ = env.step((STAY, STAY))
        assert reward == 0.0 and not terminated
        assert truncated == (i == MAX_ITERATIONS)
    assert env.iterations == MAX_ITERATIONS


def test_reset_places_three_distinct_cells():
    env = PursuitEnv()
    rng = np.random.default_rng(9)
    seen = set()
    for _ in range(500):
        (o1, o2), _ = env.reset(rng=rng)
        cells = [env.prey, *env.predators]
        assert len(set(cells)) == 3 and all(pursuit.in_bounds(*c) for c in cells)
        assert o1 == pursuit.observe(env.predators[0], env.predators[1], env.prey)
        assert o2 == pursuit.observe(env.predators[1], env.predators[0], env.prey)
        assert env.iterations == 0
        seen.add(env.prey)
    assert len(seen) > 220  # spread over the grid (about 285 expected)


def test_env_rejects_bad_actions():
    env = PursuitEnv()
    env.reset(seed=1)
    with pytest.raises(ValueError):
        env.step((0, 5))


# --- encoding and symmetries -----------------------------------------------------------


@given(states)
def test_encode_decode_round_trip(state):
    index = pursuit.encode(state)
    assert 0 <= index < N_STATES
    assert pursuit.decode(index) == state
    assert pursuit.is_state(state)


@given(st.integers(0, N_STATES - 1))
def test_decode_encode_round_trip(index):
    state = pursuit.decode(index)
    assert pursuit.is_state(state)
    assert pursuit.encode(state) == index


def test_encode_extremes():
    assert N_STATES == 39**4
    assert pursuit.encode((-19, -19, -19, -19)) == 0
    assert pursuit.encode((19, 19, 19, 19)) == N_STATES - 1
    assert pursuit.encode((-19, -19, -19, -18)) == 1


@pytest.mark.parametrize(
    "bad",
    [
        (20, 0, 0, 0),
        (0, -20, 0, 0),
        (0, 0, 0),
        (0, 0, 0, 0, 0),
        (0.0, 0, 0, 0),
        (False, 0, 0, 0),
        [0, 0, 0, 0],
        None,
    ],
)
def test_is_state_rejects(bad):
    assert not pursuit.is_state(bad)


@given(states)
def test_rotate_four_times_is_identity(state):
    assert pursuit.rotate(state, 4) == state
    r = state
    for _ in range(4):
        r = pursuit.rotate(r)
    assert r == state
    assert pursuit.rotate(pursuit.rotate(state), 3) == state
    assert pursuit.rotate(state, 2) == tuple(-v for v in state)
    assert pursuit.rotate(state, 0) == state
    assert pursuit.is_state(pursuit.rotate(state))


@given(action)
def test_rotate_action_four_times_is_identity(a):
    assert pursuit.rotate_action(a, 4) == a
    assert pursuit.rotate_action(pursuit.rotate_action(a), 3) == a


def test_rotation_is_clockwise_on_screen():
    assert [pursuit.rotate_action(a) for a in pursuit.ACTIONS] == [RIGHT, LEFT, UP, DOWN, STAY]
    # The prey straight above (self - prey = (0, 1)) is to the right after a quarter turn.
    assert pursuit.rotate((0, 0, 0, 1))[2:] == (-1, 0)


def turn(c):
    """A cell turned clockwise on screen about the grid's centre (the grid maps to itself)."""
    return (SIZE - 1 - c[1], c[0])


def flip_x(c):
    return (SIZE - 1 - c[0], c[1])


def flip_y(c):
    return (c[0], SIZE - 1 - c[1])


@given(three_cells, action, st.integers(0, 3))
def test_rotate_action_is_consistent_with_rotate(cells, a, k):
    me, other, prey = cells

    def turn_k(c):
        for _ in range(k):
            c = turn(c)
        return c

    state = pursuit.observe(me, other, prey)
    after = pursuit.observe(pursuit.moved(me, a), other, prey)
    turned = [turn_k(c) for c in cells]
    assert pursuit.observe(*turned) == pursuit.rotate(state, k)
    turned_after = pursuit.observe(
        pursuit.moved(turned[0], pursuit.rotate_action(a, k)), turned[1], turned[2]
    )
    assert turned_after == pursuit.rotate(after, k)


@given(
    three_cells.filter(lambda cs: all(2 <= v <= SIZE - 3 for c in cs for v in c)),
    action,
    st.integers(-1, 1),
    st.integers(-1, 1),
)
def test_rotate_action_away_from_walls(cells, a, sx, sy):
    # Away from walls the rotated move gives the rotated state wherever the three stand:
    # put them at the turned offsets around a shifted copy of ``me``.
    me, other, prey = cells
    state = pursuit.observe(me, other, prey)
    after = pursuit.observe(pursuit.moved(me, a), other, prey)
    rot = pursuit.rotate(state)
    me2 = (10 + sx, 10 + sy)
    other2 = (me2[0] - rot[0], me2[1] - rot[1])
    prey2 = (me2[0] - rot[2], me2[1] - rot[3])
    assert pursuit.observe(me2, other2, prey2) == rot
    moved2 = pursuit.moved(me2, pursuit.rotate_action(a))
    assert pursuit.observe(moved2, other2, prey2) == pursuit.rotate(after)


@given(states)
def test_mirrors_are_involutions(state):
    assert pursuit.mirror_x(pursuit.mirror_x(state)) == state
    assert pursuit.mirror_y(pursuit.mirror_y(state)) == state
    # Both mirrors together are a half turn.
    assert pursuit.mirror_x(pursuit.mirror_y(state)) == pursuit.rotate(state, 2)


def test_mirror_action_tables_are_involutions():
    for table in (pursuit.MIRROR_X_ACTION, pursuit.MIRROR_Y_ACTION):
        assert all(table[table[a]] == a for a in pursuit.ACTIONS)
    assert pursuit.MIRROR_X_ACTION == (UP, DOWN, RIGHT, LEFT, STAY)
    assert pursuit.MIRROR_Y_ACTION == (DOWN, UP, LEFT, RIGHT, STAY)


@given(three_cells, action)
def test_mirror_actions_are_consistent_with_the_mirrors(cells, a):
    me, other, prey = cells
    after = pursuit.observe(pursuit.moved(me, a), other, prey)
    for flip, mirror, table in (
        (flip_x, pursuit.mirror_x, pursuit.MIRROR_X_ACTION),
        (flip_y, pursuit.mirror_y, pursuit.MIRROR_Y_ACTION),
    ):
        f = [flip(c) for c in cells]
        assert pursuit.observe(*f) == mirror(pursuit.observe(me, other, prey))
        assert pursuit.observe(pursuit.moved(f[0], table[a]), f[1], f[2]) == mirror(after)


def test_manhattan_and_euclid():
    assert pursuit.manhattan(-3, 4) == 7
    assert pursuit.euclid(3, -4) == 5.0
    assert pursuit.euclid(0, 0) == 0.0

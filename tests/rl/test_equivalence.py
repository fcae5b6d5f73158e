"""The compiled rules against the plain-Python ones, and bit-for-bit reproducible runs."""

from __future__ import annotations

import numpy as np
import pytest

from app.rl.agents.config import (
    PURSUIT_LEARNER,
    SOCCER_LEARNER,
    AgentSpec,
    PursuitOptions,
    SoccerOptions,
)
from app.rl.domains import pursuit, soccer
from app.rl.domains import pursuit_kernel as pk
from app.rl.domains import soccer_kernel as sk
from app.rl.domains.registry import PURSUIT, SOCCER
from app.rl.engine import Trainer
from app.rl.hooks import load_hooks
from app.rl.training import Procedure, run_procedure

# --- soccer ----------------------------------------------------------------------------


def kernel_state(ep: np.ndarray) -> tuple[int, ...]:
    return tuple(int(v) for v in ep[sk.ME_X : sk.BALL + 1])


def learner_policy(state, gen: np.random.Generator, mode: int) -> int:
    """Actions for the drive: random, mostly STAY (draws), or heading for the goal."""
    if mode == 0 or gen.random() < 0.3:
        return int(gen.integers(5))
    if mode == 1:
        return soccer.STAY
    me_x, me_y, opp_x, opp_y, ball = state
    if ball:
        if me_y < 3:
            return soccer.DOWN
        if me_y > 4:
            return soccer.UP
        return soccer.RIGHT
    if me_y != opp_y:
        return soccer.UP if opp_y < me_y else soccer.DOWN
    return soccer.RIGHT if opp_x > me_x else soccer.LEFT


def test_soccer_kernel_matches_the_environment():
    ends = {"win": 0, "loss": 0, "draw": 0}
    for seed in range(150):
        avoid = seed % 2 == 1
        mode = seed % 3
        env = soccer.SoccerEnv(avoid_collisions=avoid)
        env_rng = np.random.default_rng(seed)
        ker_rng = np.random.default_rng(seed)
        actions = np.random.default_rng(10_000 + seed)
        ep = np.zeros(sk.EP_SIZE, dtype=np.int64)
        for _ in range(3):
            state, _ = env.reset(rng=env_rng)
            sk.reset(ep, ker_rng)
            assert kernel_state(ep) == state
            assert ep[sk.MOVES] == 0
            while True:
                a = learner_policy(state, actions, mode)
                state, reward, terminated, truncated, _ = env.step(a)
                k_reward = sk.step(ep, a, ker_rng, avoid)
                assert kernel_state(ep) == state, (seed, env.moves)
                assert k_reward == reward
                assert sk.encode(ep) == soccer.encode(state)
                assert ep[sk.MOVES] == env.moves
                k_terminated = k_reward != 0
                k_truncated = not k_terminated and ep[sk.MOVES] >= sk.MAX_MOVES
                assert (k_terminated, k_truncated) == (terminated, truncated)
                if terminated or truncated:
                    ends["win" if reward > 0 else "loss" if reward < 0 else "draw"] += 1
                    break
        # Both drew exactly as many numbers.
        assert env_rng.random() == ker_rng.random()
    assert all(count > 5 for count in ends.values()), ends


def test_soccer_kernel_opponent_matches_the_policy():
    gen = np.random.default_rng(0)
    ep = np.zeros(sk.EP_SIZE, dtype=np.int64)
    for index in gen.integers(0, soccer.N_STATES, size=3000):
        state = soccer.decode(int(index))
        if state[0:2] == state[2:4]:
            continue
        ep[sk.ME_X : sk.BALL + 1] = state
        seed = int(index)
        for avoid in (False, True):
            py = soccer.opponent_action(state, np.random.default_rng(seed), avoid)
            assert sk.opponent(ep, np.random.default_rng(seed), avoid) == py


def test_soccer_kernel_potential_matches():
    ep = np.zeros(sk.EP_SIZE, dtype=np.int64)
    for index in range(0, soccer.N_STATES, 7):
        state = soccer.decode(index)
        ep[sk.ME_X : sk.BALL + 1] = state
        assert sk.encode(ep) == index
        rng = np.random.default_rng(index)
        assert sk.potential(ep, False, rng) == soccer.potential(state)
        if state[4]:
            row = soccer.GOAL_ROWS[0] if np.random.default_rng(index).random() < 0.5 else 4
            assert sk.potential(ep, True, np.random.default_rng(index)) == soccer.potential(state, row)


# --- pursuit ---------------------------------------------------------------------------


def kernel_cells(ep: np.ndarray) -> tuple[tuple[int, int], ...]:
    return (
        (int(ep[pk.PREY_X]), int(ep[pk.PREY_Y])),
        (int(ep[pk.P1_X]), int(ep[pk.P1_Y])),
        (int(ep[pk.P2_X]), int(ep[pk.P2_Y])),
    )


def chase(me, prey, gen: np.random.Generator) -> int:
    """Mostly toward the prey, sometimes at random."""
    if gen.random() < 0.3:
        return int(gen.integers(5))
    dx, dy = prey[0] - me[0], prey[1] - me[1]
    if abs(dx) >= abs(dy) and dx:
        return pursuit.RIGHT if dx > 0 else pursuit.LEFT
    if dy:
        return pursuit.DOWN if dy > 0 else pursuit.UP
    return pursuit.STAY


def test_pursuit_kernel_matches_the_environment():
    captures = {1: 0, 2: 0}
    for seed in range(150):
        env = pursuit.PursuitEnv()
        env_rng = np.random.default_rng(seed)
        ker_rng = np.random.default_rng(seed)
        actions = np.random.default_rng(50_000 + seed)
        ep = np.zeros(pk.EP_SIZE, dtype=np.int64)
        for _ in range(3):
            (o1, o2), _ = env.reset(rng=env_rng)
            pk.reset(ep, ker_rng)
            assert kernel_cells(ep) == (env.prey, *env.predators)
            assert ep[pk.ITERATION] == 0
            for _ in range(300):
                a1 = chase(env.predators[0], env.prey, actions)
                a2 = chase(env.predators[1], env.prey, actions)
                (o1, o2), reward, terminated, _, info = env.step((a1, a2))
                captured = pk.step(ep, a1, a2, ker_rng)
                assert kernel_cells(ep) == (env.prey, *env.predators), seed
                assert captured == info["captured_by"]
                assert reward == (1.0 if captured else 0.0)
                assert ep[pk.ITERATION] == env.iterations
                assert pk.encode(ep, pk.P1_X, pk.P2_X) == pursuit.encode(o1)
                assert pk.encode(ep, pk.P2_X, pk.P1_X) == pursuit.encode(o2)
                if terminated:
                    captures[captured] += 1
                    break
        assert env_rng.random() == ker_rng.random()
    assert captures[1] > 5 and captures[2] > 5, captures


def test_pursuit_moves_one_by_one_are_the_step():
    for seed in range(40):
        whole, pieces = pursuit.PursuitEnv(), pursuit.PursuitEnv()
        whole.reset(rng=np.random.default_rng(seed))
        pieces.reset(rng=np.random.default_rng(seed))
        actions = np.random.default_rng(90_000 + seed)
        for _ in range(300):
            a1 = chase(whole.predators[0], whole.prey, actions)
            a2 = chase(whole.predators[1], whole.prey, actions)
            _, _, terminated, _, info = whole.step((a1, a2))
            pieces.move_prey()
            captured_by = 1 if pieces.move_predator(0, a1) else 2 if pieces.move_predator(1, a2) else 0
            assert (pieces.prey, pieces.predators, pieces.iterations) == (
                whole.prey,
                whole.predators,
                whole.iterations,
            )
            assert captured_by == info["captured_by"]
            assert (pieces.observation(0), pieces.observation(1)) == whole.observations()
            if terminated:
                break
        assert whole.rng.random() == pieces.rng.random()


def test_pursuit_kernel_prey_matches_on_crowded_boards():
    gen = np.random.default_rng(1)
    ep = np.zeros(pk.EP_SIZE, dtype=np.int64)
    for trial in range(3000):
        prey = (int(gen.integers(0, 20)), int(gen.integers(0, 20)))
        p1 = (
            min(max(prey[0] + int(gen.integers(-1, 2)), 0), 19),
            min(max(prey[1] + int(gen.integers(-1, 2)), 0), 19),
        )
        p2 = (
            min(max(prey[0] + int(gen.integers(-2, 3)), 0), 19),
            min(max(prey[1] + int(gen.integers(-2, 3)), 0), 19),
        )
        if len({prey, p1, p2}) < 3:
            continue
        ep[pk.PREY_X : pk.P2_Y + 1] = (*prey, *p1, *p2)
        py = pursuit.prey_action(prey, p1, p2, np.random.default_rng(trial))
        assert pk.prey_action(ep, np.random.default_rng(trial)) == py


# --- reproducible runs -----------------------------------------------------------------

SOCCER_Q = AgentSpec("Q", SOCCER_LEARNER, SoccerOptions())
PURSUIT_Q = AgentSpec("Q", PURSUIT_LEARNER, PursuitOptions())
PURSUIT_TIMED = AgentSpec("Q", PURSUIT_LEARNER, PursuitOptions(study_timing=True))
SIMILAR = """
def similar(state, action):
    me_x, me_y, opp_x, opp_y, ball = state
    mirrored = (me_x, 7 - me_y, opp_x, 7 - opp_y, ball)
    return [(mirrored, (1, 0, 2, 3, 4)[action], 0.5)]
"""


def curve(domain, spec, procedure, seed, hooks=None, repetitions=None):
    result = run_procedure(domain, spec, hooks, procedure, seed, repetitions)
    return result.curves, result.env_steps, result.q_updates


@pytest.mark.parametrize(
    ("domain", "spec", "procedure"),
    [
        (SOCCER, SOCCER_Q, Procedure(name="t", train_games=200, batch_games=50, test_games=300)),
        (
            SOCCER,
            AgentSpec(
                "Q",
                SOCCER_LEARNER,
                SoccerOptions(random_goal_potential=True, opponent_avoids_collisions=True),
            ),
            Procedure(name="t", train_games=100, batch_games=50, test_games=100),
        ),
        (PURSUIT, PURSUIT_Q, Procedure(name="t", train_games=20, batch_games=10, test_games=0)),
        (PURSUIT, PURSUIT_Q, Procedure(name="t", train_games=10, batch_games=5, test_games=5)),
        (PURSUIT, PURSUIT_TIMED, Procedure(name="t", train_games=10, batch_games=5, test_games=5)),
    ],
)
def test_run_is_reproducible_for_a_seed(domain, spec, procedure):
    first = curve(domain, spec, procedure, seed=3)
    again = curve(domain, spec, procedure, seed=3)
    other = curve(domain, spec, procedure, seed=4)
    assert first == again
    assert first[1] > 0 and first[2] > 0
    assert other != first
    assert other[0] != first[0] or other[1] != first[1]


def test_qs_run_is_reproducible_for_a_seed():
    def run(seed):
        hooks = load_hooks(SIMILAR, "QS", SOCCER.rules)
        spec = AgentSpec("QS", SOCCER_LEARNER, SoccerOptions())
        return curve(
            SOCCER, spec, Procedure(name="t", train_games=100, batch_games=50, test_games=200), seed, hooks
        )

    assert run(8) == run(8)
    assert run(8) != run(9)


def test_repetitions_do_not_depend_on_the_count():
    procedure = Procedure(name="t", train_games=100, batch_games=50, test_games=100)
    one = run_procedure(SOCCER, SOCCER_Q, None, procedure, seed=11, repetitions=1)
    three = run_procedure(SOCCER, SOCCER_Q, None, procedure, seed=11, repetitions=3)
    assert three.curves[0] == one.curves[0]
    assert len(three.curves) == 3 and three.curves[1] != three.curves[2]


@pytest.mark.parametrize(
    ("domain", "spec", "games"),
    [(SOCCER, SOCCER_Q, 300), (PURSUIT, PURSUIT_Q, 15), (PURSUIT, PURSUIT_TIMED, 15)],
)
def test_trainer_tables_are_identical_for_a_seed(domain, spec, games):
    a = Trainer(domain, spec, None, np.random.default_rng(21))
    b = Trainer(domain, spec, None, np.random.default_rng(21))
    c = Trainer(domain, spec, None, np.random.default_rng(22))
    ra, rb, rc = (t.play(games, learning=True) for t in (a, b, c))
    assert np.array_equal(ra, rb)
    assert a.env_steps == b.env_steps and a.q_updates == b.q_updates
    for la, lb in zip(a.learners, b.learners, strict=True):
        assert np.array_equal(la.q, lb.q)
        assert np.any(la.q != 0)
    assert not np.array_equal(ra, rc) or a.env_steps != c.env_steps
    # Greedy play continues identically too.
    assert np.array_equal(a.play(games, learning=False), b.play(games, learning=False))


def test_pursuit_results_respect_the_cap():
    # Both predators greedy on STAY never move: every game hits the 5,000 cap.
    trainer = Trainer(PURSUIT, PURSUIT_Q, None, np.random.default_rng(0))
    for learner in trainer.learners:
        learner.q[:, pursuit.STAY] = 1.0
    results = trainer.play(3, learning=False)
    assert results.tolist() == [pursuit.MAX_ITERATIONS] * 3
    assert trainer.env_steps == 3 * pursuit.MAX_ITERATIONS


def test_study_timing_learns_otherwise_from_the_same_numbers():
    plain = Trainer(PURSUIT, PURSUIT_Q, None, np.random.default_rng(4))
    timed = Trainer(PURSUIT, PURSUIT_TIMED, None, np.random.default_rng(4))
    plain.play(10, learning=True)
    timed.play(10, learning=True)
    assert not np.array_equal(plain.learners[0].q, timed.learners[0].q)

"""The compiled Mario twin against the plain-Python game: the same levels, ticks and states, bit for bit.

Positions are compared with ``==`` (identical float64, not close). The scripted episodes are
checked to contain every event the game has (stomps, hurts, deaths, power-ups, coins,
fireball kills, time-outs, wins), so that the equivalence is not shown on dull episodes only.
Deaths by falling cannot happen at difficulty 0: levels have no gaps (test_mario_level).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, NamedTuple

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.rl.domains.mario import game as gm
from app.rl.domains.mario import kernel as kn
from app.rl.domains.mario import kernel_level as kl
from app.rl.domains.mario import kernel_observe as ko
from app.rl.domains.mario import kernel_play as kp
from app.rl.domains.mario import kernel_state as ks
from app.rl.domains.mario.env import N_LEVEL_SEEDS, MarioEnv
from app.rl.domains.mario.game import BIG, DEAD, FIRE, MAX_TICKS, RUNNING, SMALL, WON, MarioGame
from app.rl.domains.mario.level import COIN, generate_level
from app.rl.domains.mario.observe import encode, observe

NOTHING, RIGHT, RIGHT_JUMP, RIGHT_RUN, RIGHT_JUMP_RUN = 0, 2, 5, 8, 11


# --- levels ----------------------------------------------------------------------------


def level_seeds() -> list[int]:
    """The first seeds, both ends of the env's range and a spread sample of it."""
    spread = np.random.default_rng(2024).integers(0, N_LEVEL_SEEDS, 3000)
    return sorted({*range(1500), N_LEVEL_SEEDS - 1, *(int(s) for s in spread)})


def test_levels_are_identical_for_many_seeds():
    g = ks.new_game()
    most = 0
    for seed in level_seeds():
        level = generate_level(seed)
        n = kl.generate_level(seed, g.cells, g.spawns, g.word)
        assert np.array_equal(g.cells, level.cells), seed
        assert np.array_equal(g.spawns[:n], level.spawns), seed
        assert kl.ground_top(g.cells, 0) == level.start_floor, seed
        most = max(most, n)
    assert 0 < most < kl.MAX_SPAWNS // 4  # room to spare in the spawn table


def test_a_level_is_regenerated_over_an_older_one():
    g = ks.new_game()
    kl.generate_level(7, g.cells, g.spawns, g.word)
    n = kl.generate_level(8, g.cells, g.spawns, g.word)
    level = generate_level(8)
    assert np.array_equal(g.cells, level.cells)
    assert np.array_equal(g.spawns[:n], level.spawns)


# --- the plain game, tick by tick, with its events --------------------------------------


class Trace(NamedTuple):
    """A plain episode as ``kernel_play.Played`` records one, and what happened in it."""

    start: int
    rewards: np.ndarray
    keys: np.ndarray
    status: np.ndarray
    bonus: np.ndarray
    x: np.ndarray
    y: np.ndarray
    events: Counter[str]


def counted(events: Counter[str], name: str, fn: Callable[..., Any], when: Callable[..., bool]) -> Any:
    """``fn`` counting its calls in ``events[name]`` when ``when(game, result, before)`` holds."""

    def wrapper(game: Any, *args: Any) -> Any:
        before = game.mario.mode if isinstance(game, MarioGame) else None
        result = fn(game, *args)
        if when(game, result, before):
            events[name] += 1
        return result

    return wrapper


def always(game: Any, result: Any, before: Any) -> bool:
    """Count every call."""
    return True


@contextmanager
def recording() -> Iterator[Counter[str]]:
    """Count the plain game's events by wrapping its module functions (they call each other
    through the module, so the wrappers see every call)."""
    events: Counter[str] = Counter()
    wrapped = {
        "stomp": ("stomp", always),
        "hurt": ("hurt", lambda game, result, before: game.mario.mode < before),
        "grant_power_up": ("power_up", always),
        "throw_fireball": ("fireball", always),
        # check_contacts asks only about live pairs: every hit is a kill.
        "fireball_hits": ("fireball_kill", lambda fireball, result, before: result),
        "bump_above": ("bumped_block", always),
    }
    originals = {name: getattr(gm, name) for name in wrapped}
    try:
        for name, (event, when) in wrapped.items():
            setattr(gm, name, counted(events, event, originals[name], when))
        yield events
    finally:
        for name, fn in originals.items():
            setattr(gm, name, fn)


def end_events(game: MarioGame) -> Counter[str]:
    """How the episode ended."""
    if game.status == WON:
        return Counter(win=1)
    if game.status == DEAD:
        return Counter(timeout=1) if game.timed_out else Counter(enemy_death=1)
    return Counter()


def play_plain(level_seed: int, mode: int, actions: list[int]) -> Trace:
    """The plain game's episode with ``actions`` (until it ends), recorded as play_actions does."""
    game = MarioGame(generate_level(level_seed), mode)
    start = encode(observe(game))
    rows: list[tuple[int, int, int, int]] = []
    where: list[tuple[float, float]] = []
    coins = int(np.count_nonzero(game.cells == COIN))
    with recording() as events:
        for action in actions:
            if game.status != RUNNING:
                break
            reward = game.tick(action)
            rows.append((reward, encode(observe(game)), game.status, game.bonus))
            where.append((game.mario.x, game.mario.y))
    events["coin"] = coins - int(np.count_nonzero(game.cells == COIN))
    events.update(end_events(game))
    table = np.array(rows, dtype=np.int64).reshape(-1, 4)
    xy = np.array(where, dtype=np.float64).reshape(-1, 2)
    return Trace(start, *table.T, xy[:, 0], xy[:, 1], events)  # type: ignore[call-arg]


def first_difference(a: np.ndarray, b: np.ndarray) -> int | None:
    """The first tick where two equal-length series differ, if any."""
    differ = np.flatnonzero(a != b)
    return int(differ[0]) if differ.size else None


def assert_same_episode(level_seed: int, mode: int, actions: list[int]) -> Trace:
    """play_actions matches the plain game at every tick; the plain trace."""
    plain = play_plain(level_seed, mode, actions)
    played = kp.play_actions(level_seed, mode, np.array(actions, dtype=np.int64))
    where = (level_seed, mode)
    assert played.start == plain.start, where
    assert len(played.rewards) == len(plain.rewards), where
    for name in ("rewards", "keys", "status", "bonus", "x", "y"):
        mine, theirs = getattr(played, name), getattr(plain, name)
        assert mine.dtype == theirs.dtype, name
        assert first_difference(mine, theirs) is None, (where, name, first_difference(mine, theirs))
    return plain


# --- scripted episodes -----------------------------------------------------------------


def hops(period: int, ticks: int = MAX_TICKS) -> list[int]:
    """Run right, holding JUMP for ``period`` ticks and releasing it for one (a new jump)."""
    cycle = [RIGHT_JUMP_RUN] * period + [RIGHT_RUN]
    return (cycle * (ticks // len(cycle) + 1))[:ticks]


def fire_hops(ticks: int = MAX_TICKS) -> list[int]:
    """Hops with RUN pressed anew every other tick: fire Mario throws whenever he may."""
    cycle = [RIGHT_JUMP_RUN, RIGHT_JUMP, RIGHT_JUMP_RUN, RIGHT_JUMP, RIGHT_JUMP_RUN, RIGHT]
    return (cycle * (ticks // len(cycle) + 1))[:ticks]


def random_actions(seed: int, rush: float, ticks: int = MAX_TICKS) -> list[int]:
    """Uniform actions, or RIGHT+JUMP+RUN with probability ``rush``."""
    rng = np.random.default_rng(seed)
    uniform = rng.integers(0, gm.N_ACTIONS, ticks)
    return [RIGHT_JUMP_RUN if u < rush else int(a) for a, u in zip(uniform, rng.random(ticks), strict=True)]


SCRIPTS: dict[str, Callable[[int], list[int]]] = {
    "idle": lambda seed: [NOTHING] * MAX_TICKS,
    "walk": lambda seed: [RIGHT] * MAX_TICKS,
    "hops": lambda seed: hops(4 + seed % 4),
    "fire_hops": lambda seed: fire_hops(),
    "random": lambda seed: random_actions(seed, 0.0),
    "rush": lambda seed: random_actions(seed, 0.6),
}
SCRIPT_SEEDS = {
    "idle": (1,),
    "walk": (2, 3, 8),
    "hops": (2, 3, 8, 13),
    "fire_hops": (3, 5, 13),
    "random": (3, 8),
    "rush": (1, 2, 5, 8, 13),
}
"""Level seeds whose episodes, in the three modes, hold every event between them."""
SCRIPTED = [
    (name, seed, mode)
    for name, seeds in SCRIPT_SEEDS.items()
    for seed in seeds
    for mode in (SMALL, BIG, FIRE)
]


@pytest.fixture(scope="module")
def scripted_events() -> Counter[str]:
    """Every scripted episode checked against play_actions; their events added up."""
    total: Counter[str] = Counter()
    for name, seed, mode in SCRIPTED:
        total.update(assert_same_episode(seed, mode, SCRIPTS[name](seed)).events)
    return total


EVENTS = (
    "stomp",
    "hurt",
    "power_up",
    "bumped_block",
    "coin",
    "fireball",
    "fireball_kill",
    "enemy_death",
    "timeout",
    "win",
)


@pytest.mark.parametrize("event", EVENTS)
def test_scripted_episodes_match_and_cover_every_event(scripted_events, event):
    assert scripted_events[event] >= 3, scripted_events


def test_scripted_episodes_end_in_wins_deaths_and_time_outs(scripted_events):
    ends = scripted_events["win"] + scripted_events["enemy_death"] + scripted_events["timeout"]
    assert ends == len(SCRIPTED)  # every scripted episode is played to its end


def test_the_comparison_sees_a_one_ulp_difference(monkeypatch):
    monkeypatch.setattr(gm, "X_DAMPING", float(np.nextafter(gm.X_DAMPING, 1.0)))
    with pytest.raises(AssertionError):
        assert_same_episode(2, BIG, SCRIPTS["rush"](2))


# --- the whole state, tick by tick -----------------------------------------------------


def mario_row(game: MarioGame) -> list[float]:
    """The plain Mario in MARIO_SLOTS order."""
    extra = {"prev_x": game.prev_x, "prev_y": game.prev_y}
    return [float(extra[n] if n in extra else getattr(game.mario, n)) for n in ks.MARIO_SLOTS.names]


def body_rows(bodies: list[Any], names: tuple[str, ...]) -> np.ndarray:
    """Plain bodies as rows of a slot table."""
    rows = [[float(getattr(body, n)) for n in names] for body in bodies]
    return np.array(rows, dtype=np.float64).reshape(-1, len(names))


def game_row(game: MarioGame) -> list[int]:
    """The plain game's counters in GAME_SLOTS order."""
    values = {
        "bonus": game.bonus,
        "ticks": game.ticks,
        "status": game.status,
        "timed_out": int(game.timed_out),
        "n_spawns": len(game.spawns),
        "next_spawn": game.next_spawn,
        "n_enemies": len(game.enemies),
        "n_fireballs": len(game.fireballs),
    }
    return [values[n] for n in ks.GAME_SLOTS.names]


def assert_same_state(game: MarioGame, g: ks.Game) -> None:
    """Every array of the compiled game equals the plain game's attributes."""
    assert g.game.tolist() == game_row(game)
    assert g.mario.tolist() == mario_row(game)
    n_enemies, n_fireballs = len(game.enemies), len(game.fireballs)
    assert np.array_equal(g.enemies[:n_enemies], body_rows(game.enemies, ks.ENEMY_SLOTS.names))
    assert np.array_equal(g.fireballs[:n_fireballs], body_rows(game.fireballs, ks.FIREBALL_SLOTS.names))
    assert np.array_equal(g.cells, game.cells)
    assert ko.observe(g, g.state) == encode(observe(game))
    assert tuple(g.state.tolist()) == observe(game)


@pytest.mark.parametrize(
    ("name", "seed", "mode"), [("hops", 2, FIRE), ("fire_hops", 5, FIRE), ("rush", 8, BIG)]
)
def test_every_slot_matches_the_plain_game_at_every_tick(name, seed, mode):
    game = MarioGame(generate_level(seed), mode)
    g = ks.new_game()
    kn.reset(g, seed, mode)
    assert_same_state(game, g)
    for action in SCRIPTS[name](seed):
        assert kn.tick(g, action) == game.tick(action), game.ticks
        assert_same_state(game, g)
        if game.status != RUNNING:
            break
    assert kn.tick(g, NOTHING) == 0  # an ended game stays as it is
    assert g.game[ks.TICKS] == game.ticks


# --- generated action sequences --------------------------------------------------------

actions_runs = st.lists(st.tuples(st.integers(0, gm.N_ACTIONS - 1), st.integers(1, 25)), max_size=40)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, N_LEVEL_SEEDS - 1), st.sampled_from((SMALL, BIG, FIRE)), actions_runs)
def test_generated_action_sequences_match(level_seed, mode, runs):
    actions = [action for action, repeat in runs for _ in range(repeat)]
    assert_same_episode(level_seed, mode, actions)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, N_LEVEL_SEEDS - 1), st.sampled_from((SMALL, BIG, FIRE)), st.lists(st.integers(0, 11)))
def test_generated_single_tick_actions_match(level_seed, mode, actions):
    assert_same_episode(level_seed, mode, actions)


def test_play_actions_stops_at_the_end_of_the_episode():
    played = kp.play_actions(3, SMALL, np.array([NOTHING] * (MAX_TICKS + 50)))
    assert len(played.rewards) <= MAX_TICKS
    assert played.status[-1] == DEAD
    assert (played.status[:-1] == RUNNING).all()
    assert played.bonus[-1] == played.rewards.sum()


# --- random play -----------------------------------------------------------------------


def plain_random(n_games: int, rng: np.random.Generator, rush: float) -> list[tuple[int, int, int]]:
    """play_random's games in the plain env, drawing the same numbers in the same order."""
    env, results = MarioEnv(), []
    for _ in range(n_games):
        env.reset(rng=rng)
        terminated = False
        while not terminated:
            action = RIGHT_JUMP_RUN if rng.random() < rush else int(rng.random() * gm.N_ACTIONS)
            _, _, terminated, _, info = env.step(action)
        results.append((info["ticks"], info["score"], env.game.status))
    return results


@pytest.mark.parametrize("rush", [0.0, 0.5, 0.9])
def test_play_random_plays_the_env_s_games(rush):
    n_games = 6
    results = np.zeros((n_games, 3), dtype=np.int64)
    rng, plain_rng = np.random.default_rng(11), np.random.default_rng(11)
    total = kp.play_random(n_games, ks.new_game(), rng, rush, results)
    expected = plain_random(n_games, plain_rng, rush)
    assert [tuple(row) for row in results.tolist()] == expected
    assert total == results[:, kp.RESULT_TICKS].sum()
    assert rng.random() == plain_rng.random()  # both drew exactly as many numbers


def test_play_random_results_are_sane():
    n_games = 200
    results = np.zeros((n_games, 3), dtype=np.int64)
    total = kp.play_random(n_games, ks.new_game(), np.random.default_rng(5), 0.7, results)
    ticks, bonus, status = results.T
    assert ((ticks >= 1) & (ticks <= MAX_TICKS)).all()
    assert np.isin(status, (WON, DEAD)).all()
    assert total == ticks.sum()
    won = status == WON
    assert 0 < won.sum() < n_games  # rushing wins some games and loses others
    assert (bonus[won] >= gm.WIN_BONUS + 2 * gm.HURT_PENALTY).all()  # a winner is hurt at most twice
    assert bonus[~won].mean() < 0  # the death penalty outweighs what a loser collects
    assert (status[ticks == MAX_TICKS] == DEAD).all()  # the time-out


def test_big_and_fire_modes_start_two_cells_tall():
    g = ks.new_game()
    for mode, height in ((SMALL, gm.SMALL_HEIGHT), (BIG, gm.BIG_HEIGHT), (FIRE, gm.BIG_HEIGHT)):
        kn.reset(g, 4, mode)
        assert g.mario[ks.HEIGHT] == height
        assert g.mario[ks.MODE] == mode

"""Compiled pursuit: the same rules as ``pursuit.py``, drawing the same random numbers.

Two learners (one per predator) share one hook cache. By default both predators choose
from the iteration's start and learn over the whole iteration; with the study_timing option
each learns over its own move and chooses right after it (``study_iteration``). ``ep``
(EPISODE_SLOTS) holds the episode in progress so a call can stop between iterations and the
next call goes on exactly there; ``opts`` are the study options (OPTION_SLOTS).
"""

from __future__ import annotations

import math

import numpy as np

from app.rl.agents.callbacks import prefetch_row
from app.rl.agents.jit import hot, top
from app.rl.agents.kernels import (
    C_MODE,
    C_TIES,
    FAILED,
    GROW,
    OK,
    P_EPSILON,
    S_STEPS,
    after_choice,
    cache_full,
    choose,
    clear_traces,
    shaped_reward,
    td_update,
    values,
)
from app.rl.agents.slots import Slots
from app.rl.agents.tables import RAW
from app.rl.domains.pursuit import MAX_ITERATIONS, PREY_RANDOM, SIZE, SPAN

EPISODE_SLOTS = Slots(
    np.int64,
    (
        "in_game",
        "prey_x",
        "prey_y",
        "predator_1_x",
        "predator_1_y",
        "predator_2_x",
        "predator_2_y",
        "iteration",
        "action_1",
        "action_2",
    ),
)
"""The episode in progress: whether one is, the pieces' cells, the iterations made, and the
predators' chosen actions. A cell's y follows its x (the loop reads ``ep[me + 1]``)."""
IN_GAME = EPISODE_SLOTS.index("in_game")
PREY_X = EPISODE_SLOTS.index("prey_x")
PREY_Y = EPISODE_SLOTS.index("prey_y")
P1_X = EPISODE_SLOTS.index("predator_1_x")
P1_Y = EPISODE_SLOTS.index("predator_1_y")
P2_X = EPISODE_SLOTS.index("predator_2_x")
P2_Y = EPISODE_SLOTS.index("predator_2_y")
ITERATION = EPISODE_SLOTS.index("iteration")
ACTION_1 = EPISODE_SLOTS.index("action_1")
ACTION_2 = EPISODE_SLOTS.index("action_2")
EP_SIZE = EPISODE_SLOTS.size

OPTION_SLOTS = Slots(np.int64, ("double_update_after_capture", "study_timing"))
"""The study options the loop reads, named as in PursuitOptions."""
O_DOUBLE_UPDATE = OPTION_SLOTS.index("double_update_after_capture")
O_STUDY_TIMING = OPTION_SLOTS.index("study_timing")
N_ACT = 5
DX = np.array([0, 0, -1, 1, 0], dtype=np.int64)
DY = np.array([-1, 1, 0, 0, 0], dtype=np.int64)


@hot
def encode(ep, me, other):  # type: ignore[no-untyped-def]
    """State index of the predator at ``ep[me]`` with its partner at ``ep[other]``."""
    off = SIZE - 1
    a = ep[me] - ep[other] + off
    b = ep[me + 1] - ep[other + 1] + off
    c = ep[me] - ep[PREY_X] + off
    d = ep[me + 1] - ep[PREY_Y] + off
    return ((a * SPAN + b) * SPAN + c) * SPAN + d


@hot
def reset(ep, rng):  # type: ignore[no-untyped-def]
    """Prey, predator 1, predator 2 on random distinct cells (as PursuitEnv.reset)."""
    cells = SIZE * SIZE
    prey = int(rng.random() * cells)
    first = prey
    while first == prey:
        first = int(rng.random() * cells)
    second = prey
    while second == prey or second == first:
        second = int(rng.random() * cells)
    ep[PREY_X], ep[PREY_Y] = prey % SIZE, prey // SIZE
    ep[P1_X], ep[P1_Y] = first % SIZE, first // SIZE
    ep[P2_X], ep[P2_Y] = second % SIZE, second // SIZE
    ep[ITERATION] = 0


@hot
def prey_target(ep, action):  # type: ignore[no-untyped-def]
    """Where the prey ends up with ``action`` (blocked by predators and walls)."""
    x, y = ep[PREY_X] + DX[action], ep[PREY_Y] + DY[action]
    if not (0 <= x < SIZE and 0 <= y < SIZE):
        return ep[PREY_X], ep[PREY_Y]
    if (x == ep[P1_X] and y == ep[P1_Y]) or (x == ep[P2_X] and y == ep[P2_Y]):
        return ep[PREY_X], ep[PREY_Y]
    return x, y


@hot
def distance(dx, dy):  # type: ignore[no-untyped-def]
    """Euclidean length, computed exactly as pursuit.euclid (sqrt is correctly rounded)."""
    return math.sqrt(float(dx * dx + dy * dy))


@hot
def prey_action(ep, rng):  # type: ignore[no-untyped-def]
    """Random with probability 0.2, else the farthest move from both predators, ties random."""
    if rng.random() < PREY_RANDOM:
        return int(rng.random() * N_ACT)
    best_mask = 0  # bit a set: action a is among the best
    n_best = 0
    best_value = -1.0
    for action in range(N_ACT):
        x, y = prey_target(ep, action)
        value = distance(x - ep[P1_X], y - ep[P1_Y]) + distance(x - ep[P2_X], y - ep[P2_Y])
        if value > best_value:
            best_value, best_mask, n_best = value, 1 << action, 1
        elif value == best_value:
            best_mask |= 1 << action
            n_best += 1
    pick = int(rng.random() * n_best)
    for action in range(N_ACT):
        if best_mask & (1 << action):
            if pick == 0:
                return action
            pick -= 1
    return N_ACT - 1


@hot
def move_predator(ep, me, other, action):  # type: ignore[no-untyped-def]
    """Move one predator; True if it caught the prey."""
    x, y = ep[me] + DX[action], ep[me + 1] + DY[action]
    if not (0 <= x < SIZE and 0 <= y < SIZE):
        return False
    if x == ep[PREY_X] and y == ep[PREY_Y]:
        ep[me], ep[me + 1] = x, y
        return True
    if x == ep[other] and y == ep[other + 1]:
        return False
    ep[me], ep[me + 1] = x, y
    return False


@hot
def step(ep, a1, a2, rng):  # type: ignore[no-untyped-def]
    """One iteration (as PursuitEnv.step); the predator that captured (1 or 2), or 0."""
    ep[PREY_X], ep[PREY_Y] = prey_target(ep, prey_action(ep, rng))
    ep[ITERATION] += 1
    if move_predator(ep, P1_X, P2_X, a1):
        return 1
    if move_predator(ep, P2_X, P1_X, a2):
        return 2
    return 0


@hot
def first_action(ep, learner, cache, cfg, s, eps, rng, vals, rows, cbs):  # type: ignore[no-untyped-def]
    """A predator's first action of an episode, or -1 if a hook failed."""
    if values(learner, cache, cfg, s, vals, rows, cbs) != OK:
        return -1
    action, _ = choose(vals, N_ACT, eps, cfg[C_TIES], rng)
    return action


@hot
def learn(learner, cache, cfg, par, s, a, reward, s2, terminal, vals, rows, cbs):  # type: ignore[no-untyped-def]
    """One predator's shaped TD update; OK or FAILED."""
    r = shaped_reward(cache, cfg, s, a, s2, reward, cbs)
    if math.isnan(r):
        return FAILED
    return td_update(learner, cache, cfg, par, s, a, r, s2, terminal, vals, rows, cbs)


@hot
def next_action(learner, cache, cfg, par, s2, eps, learning, rng, vals, rows, cbs):  # type: ignore[no-untyped-def]
    """A predator's next action, applying Watkins's trace rule; -1 if a hook failed."""
    if values(learner, cache, cfg, s2, vals, rows, cbs) != OK:
        return -1
    action, greedy = choose(vals, N_ACT, eps, cfg[C_TIES], rng)
    if learning:
        after_choice(learner, par, greedy)
    return action


@hot
def end_game(ep, l1, l2, results, done):  # type: ignore[no-untyped-def]
    """Record the game's iterations and drop both learners' traces; the games now ended."""
    results[done] = ep[ITERATION]
    ep[IN_GAME] = 0
    clear_traces(l1)
    clear_traces(l2)
    return done + 1


@hot
def study_iteration(ep, l1, l2, cache, cfg, par, opts, cbs, rng, eps, learning, vals, rows):  # type: ignore[no-untyped-def]
    """One iteration with the study's decision timing; the predator that captured (1 or 2),
    0, or -1 if a hook failed.

    The prey moves; then each predator in turn moves with its pending action, learns from
    the state just before its move to the state just after it, and at once chooses its next
    action there (Watkins's trace rule follows its own choice). A capture ends the
    iteration: the other predator learns +1, terminal, for its pending action from the
    state it sees then (twice after predator 1's capture with double_update_after_capture).
    """
    ep[PREY_X], ep[PREY_Y] = prey_target(ep, prey_action(ep, rng))
    ep[ITERATION] += 1
    for turn in range(2):
        me, other, slot = (P1_X, P2_X, ACTION_1) if turn == 0 else (P2_X, P1_X, ACTION_2)
        learner, partner = (l1, l2) if turn == 0 else (l2, l1)
        s, a = encode(ep, me, other), ep[slot]
        caught = move_predator(ep, me, other, a)
        s2 = encode(ep, me, other)
        if cfg[C_MODE] == RAW:  # the row's load overlaps the shaping and the update's start
            prefetch_row(learner.q, s2)
        if learning:
            reward = 1.0 if caught else 0.0
            if learn(learner, cache, cfg, par, s, a, reward, s2, caught, vals, rows, cbs) != OK:
                return -1
        if caught:
            if learning:
                waiting = encode(ep, other, me)
                times = 2 if turn == 0 and opts[O_DOUBLE_UPDATE] else 1
                partner_action = ep[ACTION_2] if turn == 0 else ep[ACTION_1]
                for _ in range(times):
                    status = learn(
                        partner, cache, cfg, par, waiting, partner_action, 1.0, waiting, True, vals, rows, cbs
                    )
                    if status != OK:
                        return -1
            return turn + 1
        ep[slot] = next_action(learner, cache, cfg, par, s2, eps, learning, rng, vals, rows, cbs)
        if ep[slot] < 0:
            return -1
    return 0


@top
def play(n_games, learning, ep, l1, l2, cache, cfg, par, opts, cbs, rng, results, stats, vals, rows):  # type: ignore[no-untyped-def]
    """Play until ``n_games`` end (learning or greedy); (status, games ended).

    ``vals`` and ``rows`` are scratch buffers, given so that the loop allocates nothing.
    """
    eps = par[P_EPSILON] if learning else 0.0
    done = 0
    while done < n_games:
        if cache_full(cache, 2):
            return GROW, done
        if ep[IN_GAME] == 0:
            reset(ep, rng)
            ep[ACTION_1] = first_action(ep, l1, cache, cfg, encode(ep, P1_X, P2_X), eps, rng, vals, rows, cbs)
            ep[ACTION_2] = first_action(ep, l2, cache, cfg, encode(ep, P2_X, P1_X), eps, rng, vals, rows, cbs)
            if ep[ACTION_1] < 0 or ep[ACTION_2] < 0:
                return FAILED, done
            ep[IN_GAME] = 1
        if opts[O_STUDY_TIMING]:
            captured = study_iteration(ep, l1, l2, cache, cfg, par, opts, cbs, rng, eps, learning, vals, rows)
            if captured < 0:
                return FAILED, done
            stats[S_STEPS] += 1
            if captured > 0 or ep[ITERATION] >= MAX_ITERATIONS:
                done = end_game(ep, l1, l2, results, done)
            continue
        s1, s2 = encode(ep, P1_X, P2_X), encode(ep, P2_X, P1_X)
        a1, a2 = ep[ACTION_1], ep[ACTION_2]
        captured = step(ep, a1, a2, rng)
        stats[S_STEPS] += 1
        n1, n2 = encode(ep, P1_X, P2_X), encode(ep, P2_X, P1_X)
        if cfg[C_MODE] == RAW:  # both rows' loads overlap instead of waiting in turn
            prefetch_row(l1.q, n1)
            prefetch_row(l2.q, n2)
        terminal = captured > 0
        if learning:
            reward = 1.0 if terminal else 0.0
            if learn(l1, cache, cfg, par, s1, a1, reward, n1, terminal, vals, rows, cbs) != OK:
                return FAILED, done
            times = 2 if captured == 1 and opts[O_DOUBLE_UPDATE] else 1
            for _ in range(times):
                if learn(l2, cache, cfg, par, s2, a2, reward, n2, terminal, vals, rows, cbs) != OK:
                    return FAILED, done
        if terminal or ep[ITERATION] >= MAX_ITERATIONS:
            done = end_game(ep, l1, l2, results, done)
            continue
        ep[ACTION_1] = next_action(l1, cache, cfg, par, n1, eps, learning, rng, vals, rows, cbs)
        ep[ACTION_2] = next_action(l2, cache, cfg, par, n2, eps, learning, rng, vals, rows, cbs)
        if ep[ACTION_1] < 0 or ep[ACTION_2] < 0:
            return FAILED, done
    return OK, done

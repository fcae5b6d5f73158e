"""Compiled soccer: the same rules as ``soccer.py``, drawing the same random numbers.

``ep`` (EPISODE_SLOTS) holds the game in progress so a call can stop between two moves
(when a cache must grow) and the next call goes on exactly there; ``opts`` are the study
options (OPTION_SLOTS).
"""

from __future__ import annotations

import math

import numpy as np

from app.rl.agents.jit import hot, top
from app.rl.agents.kernels import (
    C_TIES,
    FAILED,
    GROW,
    OK,
    P_EPSILON,
    P_GAMMA,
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
from app.rl.domains.soccer import GOAL_ROWS, HEIGHT, MAX_MOVES, WIDTH

EPISODE_SLOTS = Slots(np.int64, ("in_game", "me_x", "me_y", "opp_x", "opp_y", "ball", "moves", "action"))
"""The game in progress: whether one is, the players' cells, who has the ball, the moves
made, and the learner's chosen action."""
IN_GAME = EPISODE_SLOTS.index("in_game")
ME_X = EPISODE_SLOTS.index("me_x")
ME_Y = EPISODE_SLOTS.index("me_y")
OPP_X = EPISODE_SLOTS.index("opp_x")
OPP_Y = EPISODE_SLOTS.index("opp_y")
BALL = EPISODE_SLOTS.index("ball")
MOVES = EPISODE_SLOTS.index("moves")
ACTION = EPISODE_SLOTS.index("action")
EP_SIZE = EPISODE_SLOTS.size

OPTION_SLOTS = Slots(
    np.int64,
    ("builtin_shaping", "opponent_avoids_collisions", "random_goal_potential", "bootstrap_after_goal"),
)
"""The study options the loop reads, named as in SoccerOptions."""
O_BUILTIN = OPTION_SLOTS.index("builtin_shaping")
O_AVOID = OPTION_SLOTS.index("opponent_avoids_collisions")
O_RANDOM_GOAL = OPTION_SLOTS.index("random_goal_potential")
O_BOOTSTRAP = OPTION_SLOTS.index("bootstrap_after_goal")
N_ACT = 5
DX = np.array([0, 0, -1, 1, 0], dtype=np.int64)
DY = np.array([-1, 1, 0, 0, 0], dtype=np.int64)
ROW_A, ROW_B = GOAL_ROWS


@hot
def inside(x, y):  # type: ignore[no-untyped-def]
    """Whether (x, y) is on the field."""
    return 0 <= x < WIDTH and 0 <= y < HEIGHT


@hot
def encode(ep):  # type: ignore[no-untyped-def]
    """The learner's state index (as soccer.encode)."""
    return (((ep[ME_X] * HEIGHT + ep[ME_Y]) * WIDTH + ep[OPP_X]) * HEIGHT + ep[OPP_Y]) * 2 + ep[BALL]


@hot
def reset(ep, rng):  # type: ignore[no-untyped-def]
    """Start positions; the ball to either player with probability 1/2."""
    ep[ME_X], ep[ME_Y], ep[OPP_X], ep[OPP_Y] = 1, 4, 6, 3
    ep[BALL] = 1 if rng.random() < 0.5 else 0
    ep[MOVES] = 0


@hot
def toward(x, y, tx, ty):  # type: ignore[no-untyped-def]
    """Vertical first, then horizontal; LEFT when level."""
    if ty < y:
        return 0
    if ty > y:
        return 1
    return 3 if tx > x else 2


@hot
def opponent(ep, rng, avoid):  # type: ignore[no-untyped-def]
    """The hand-coded opponent's move (as soccer.opponent_action)."""
    ox, oy = ep[OPP_X], ep[OPP_Y]
    if ep[BALL] == 1:
        return toward(ox, oy, ep[ME_X], ep[ME_Y])
    goal_row = ROW_A if int(rng.random() * 2) == 0 else ROW_B
    move = toward(ox, oy, -1, goal_row)
    if avoid and ox + DX[move] == ep[ME_X] and oy + DY[move] == ep[ME_Y]:
        vertical = move == 0 or move == 1
        other = 2 if vertical else (0 if goal_row < oy else 1)
        tx, ty = ox + DX[other], oy + DY[other]
        if inside(tx, ty) and not (tx == ep[ME_X] and ty == ep[ME_Y]):
            return other
        return 4
    return move


@hot
def move_learner(ep, action):  # type: ignore[no-untyped-def]
    """The learner's move; +1 if it scored."""
    if action == 3 and ep[BALL] == 1 and ep[ME_X] == WIDTH - 1 and (ep[ME_Y] == ROW_A or ep[ME_Y] == ROW_B):
        return 1
    x, y = ep[ME_X] + DX[action], ep[ME_Y] + DY[action]
    if action == 4 or not inside(x, y):
        return 0
    if x == ep[OPP_X] and y == ep[OPP_Y]:
        ep[BALL] = 0
        return 0
    ep[ME_X], ep[ME_Y] = x, y
    return 0


@hot
def move_opponent(ep, action):  # type: ignore[no-untyped-def]
    """The opponent's move; -1 if it scored."""
    if action == 2 and ep[BALL] == 0 and ep[OPP_X] == 0 and (ep[OPP_Y] == ROW_A or ep[OPP_Y] == ROW_B):
        return -1
    x, y = ep[OPP_X] + DX[action], ep[OPP_Y] + DY[action]
    if action == 4 or not inside(x, y):
        return 0
    if x == ep[ME_X] and y == ep[ME_Y]:
        ep[BALL] = 1
        return 0
    ep[OPP_X], ep[OPP_Y] = x, y
    return 0


@hot
def step(ep, action, rng, avoid):  # type: ignore[no-untyped-def]
    """One joint move (as SoccerEnv.step); the reward."""
    opp = opponent(ep, rng, avoid)
    if rng.random() < 0.5:
        reward = move_learner(ep, action)
        if reward == 0:
            reward = move_opponent(ep, opp)
    else:
        reward = move_opponent(ep, opp)
        if reward == 0:
            reward = move_learner(ep, action)
    ep[MOVES] += 1
    return reward


@hot
def potential(ep, random_goal, rng):  # type: ignore[no-untyped-def]
    """Experiment 1's potential of the current position (as soccer.potential)."""
    if ep[BALL] == 1:
        if random_goal:
            row = ROW_A if rng.random() < 0.5 else ROW_B
            gap = abs(ep[ME_Y] - row)
        else:
            gap = min(abs(ep[ME_Y] - ROW_A), abs(ep[ME_Y] - ROW_B))
        return 1.0 / ((WIDTH - ep[ME_X]) + gap)
    return -(abs(ep[ME_X] - ep[OPP_X]) + abs(ep[ME_Y] - ep[OPP_Y])) / 15.0


@hot
def start_game(ep, learner, cache, cfg, eps, rng, vals, rows, cbs):  # type: ignore[no-untyped-def]
    """Reset the field and choose the first action; OK or FAILED."""
    reset(ep, rng)
    if values(learner, cache, cfg, encode(ep), vals, rows, cbs) != OK:
        return FAILED
    ep[ACTION], _ = choose(vals, N_ACT, eps, cfg[C_TIES], rng)
    ep[IN_GAME] = 1
    return OK


@top
def play(n_games, learning, ep, learner, cache, cfg, par, opts, cbs, rng, results, stats, vals, rows):  # type: ignore[no-untyped-def]
    """Play until ``n_games`` end (learning or greedy); (status, games ended).

    ``vals`` and ``rows`` are scratch buffers, given so that the loop allocates nothing.
    """
    eps = par[P_EPSILON] if learning else 0.0
    done = 0
    while done < n_games:
        if cache_full(cache, 1):
            return GROW, done
        if ep[IN_GAME] == 0 and start_game(ep, learner, cache, cfg, eps, rng, vals, rows, cbs) != OK:
            return FAILED, done
        s, a = encode(ep), ep[ACTION]
        phi = potential(ep, opts[O_RANDOM_GOAL], rng) if learning and opts[O_BUILTIN] else 0.0
        reward = step(ep, a, rng, opts[O_AVOID])
        stats[S_STEPS] += 1
        terminal = reward != 0
        s2 = encode(ep)
        if learning:
            r = float(reward)
            terminal_update = terminal and not opts[O_BOOTSTRAP]
            if opts[O_BUILTIN]:
                phi2 = 0.0 if terminal_update else potential(ep, opts[O_RANDOM_GOAL], rng)
                r += par[P_GAMMA] * phi2 - phi
            r = shaped_reward(cache, cfg, s, a, s2, r, cbs)
            if math.isnan(r):
                return FAILED, done
            if td_update(learner, cache, cfg, par, s, a, r, s2, terminal_update, vals, rows, cbs) != OK:
                return FAILED, done
        if terminal or ep[MOVES] >= MAX_MOVES:
            results[done] = reward
            done += 1
            ep[IN_GAME] = 0
            clear_traces(learner)
            continue
        if values(learner, cache, cfg, s2, vals, rows, cbs) != OK:
            return FAILED, done
        ep[ACTION], greedy = choose(vals, N_ACT, eps, cfg[C_TIES], rng)
        after_choice(learner, par, greedy)
    return OK, done

"""One greedy test game of a trained Mario agent, recorded tick by tick ("Watch a game").

The game runs on the plain-Python ``MarioEnv`` and reads the agent's weights where the
compiled loop would: the row of the state's key (a state training never met has values 0),
or for QA the row of the participant's abstract state. Its random numbers (the level and
mode, then the ties) are drawn in the compiled loop's order, so it is the very game
``MarioAgent.play(1, learning=False)`` would play with the same generator.

The replay carries the level once and each frame the cells its tick changed::

    {"domain": "mario-v1", "level": {"cells": [256 strings of 15 base-36 digits]},
     "frames": [...], "outcome": "...", "truncated": false, "moves": ticks}

    frame = {"t": 12, "mario": [x, y], "height": 12 | 24, "mode": "small" | "big" | "fire",
             "facing": 1 | -1, "enemies": [["goomba" | "flower", x, y], ...],
             "fireballs": [[x, y], ...], "bonus": total, "reward": change,
             "action": "RIGHT+JUMP" | None, "changes": [[column, row, kind], ...]}

Positions are game pixels (a cell is 16), of the feet's middle, y growing downward; a cell
string lists a column's kinds from the top row down (``level`` names the kinds).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from app.rl.agents.state_index import row_of_key
from app.rl.domains.mario.env import MarioEnv
from app.rl.domains.mario.game import DEAD, MODE_NAMES, WON, MarioGame
from app.rl.domains.mario.helpers import ACTION_NAMES
from app.rl.domains.mario.level import FLOWER
from app.rl.domains.mario.observe import State, encode

if TYPE_CHECKING:
    from app.rl.domains.mario.learn import MarioAgent

DOMAIN_ID = "mario-v1"
DIGITS = "0123456789abcdefghijklmnopqrstuvwxyz"


class MarioPolicy:
    """The trained agent's greedy choices, read from its weights in plain Python."""

    def __init__(self, agent: MarioAgent) -> None:
        self.agent = agent
        self.abstract = (
            agent.bridge.hooks.abstract if agent.abstracts and agent.bridge and agent.bridge.hooks else None
        )

    def values(self, state: State) -> np.ndarray:
        """Q(state, .): the weights of its row, or 0 where training gave it none."""
        row = self.row(state)
        q = self.agent.learner.q
        return q[row].copy() if row >= 0 else np.zeros(q.shape[1])

    def row(self, state: State) -> int:
        """The state's weight row, or -1."""
        if self.abstract is not None:
            assert self.agent.bridge is not None
            return self.agent.bridge.abstract_ids.get(self.abstract(state), -1)
        return int(row_of_key(self.agent.index, encode(state)))

    def act(self, state: State, rng: np.random.Generator) -> int:
        """The greedy action, ties broken at random as the compiled loop breaks them."""
        vals = self.values(state)
        top = vals.max()
        best = [a for a in range(vals.size) if vals[a] == top]
        return best[int(rng.random() * len(best))] if len(best) > 1 else best[0]


def mario_replay(agent: MarioAgent, rng: np.random.Generator) -> dict[str, Any]:
    """One greedy game of ``agent``, as the replay's plain data."""
    env, policy = MarioEnv(), MarioPolicy(agent)
    state, _ = env.reset(rng=rng)
    level = {"cells": [column_digits(column) for column in env.game.cells]}
    frames = [frame_of(env.game, None, 0, [])]
    before = env.game.cells.copy()
    while True:
        action = policy.act(state, rng)
        state, reward, terminated, _, _ = env.step(action)
        frames.append(frame_of(env.game, action, int(reward), changed_cells(before, env.game.cells)))
        before = env.game.cells.copy()
        if terminated:
            break
    game = env.game
    return {
        "domain": DOMAIN_ID,
        "level": level,
        "frames": frames,
        "outcome": outcome_of(game),
        "truncated": False,
        "moves": game.ticks,
    }


def column_digits(column: np.ndarray) -> str:
    """A column's cell kinds, top row first, one base-36 digit each."""
    return "".join(DIGITS[int(kind)] for kind in column)


def changed_cells(before: np.ndarray, after: np.ndarray) -> list[list[int]]:
    """[column, row, new kind] of every cell the tick changed."""
    return [[int(cx), int(cy), int(after[cx, cy])] for cx, cy in np.argwhere(before != after)]


def frame_of(game: MarioGame, action: int | None, reward: int, changes: list[list[int]]) -> dict[str, Any]:
    """The position after a tick (or at the start, with no action)."""
    mario = game.mario
    return {
        "t": game.ticks,
        "mario": [round(mario.x, 1), round(mario.y, 1)],
        "height": mario.height,
        "mode": MODE_NAMES[mario.mode],
        "facing": mario.facing,
        "enemies": [
            ["flower" if enemy.kind == FLOWER else "goomba", round(enemy.x, 1), round(enemy.y, 1)]
            for enemy in game.enemies
            if enemy.alive
        ],
        "fireballs": [[round(ball.x, 1), round(ball.y, 1)] for ball in game.fireballs if ball.alive],
        "bonus": game.bonus,
        "reward": reward,
        "action": None if action is None else ACTION_NAMES[action],
        "changes": changes,
    }


def outcome_of(game: MarioGame) -> str:
    """The end of the game in plain words."""
    ticks, bonus = f"{game.ticks:,} ticks", f"{game.bonus:,} bonus points"
    if game.status == WON:
        return f"Mario reached the exit after {ticks}, with {bonus}"
    if game.status == DEAD and game.timed_out:
        return f"time ran out after {ticks} (a death), with {bonus}"
    if game.status == DEAD:
        return f"Mario died after {ticks}, with {bonus}"
    return f"the game stopped after {ticks}, with {bonus}"

"""One greedy test game of a trained agent, recorded frame by frame (the "watch a game" view).

After training, the agent plays one game the way test games are played: epsilon 0, no
learning, no shaping, no similarity. The game runs in plain Python on the domain's rules
(``soccer.py``, ``pursuit.py``), reading the trained weights where the compiled loop would:
the learner's row of the state (Q), the row of its abstract state (QA), or the sum of its
tiles' rows (QA with tile coding); a state training never met is looked up through the
participant's function, as the compiled loop would. Random numbers are drawn in the
compiled loop's order from a generator seeded from the run's seed, so a replay is
reproducible and is the very game ``Trainer.play(1, learning=False)`` would play with that
generator.

Frames are plain data (see ``app.rl.frames``); at most ``MAX_FRAMES`` are kept, but the
game is always played to its end, so the outcome is the whole game's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.rl.agents.config import PursuitOptions, SoccerOptions
from app.rl.agents.tables import ABSTRACT, EMPTY, RAW
from app.rl.domains import pursuit, soccer
from app.rl.engine import Trainer, feature_mode
from app.rl.frames import PURSUIT_ID, SOCCER_ID, Frame, frame_of
from app.rl.hooks import HookError

MAX_FRAMES = 600
"""Frames kept of one game (the start and 599 moves): a Pursuit game may last 5,000."""
REPLAY_STREAM = 0x7265706C
"""Mixed into the run's seed so that the replay's numbers are not a repetition's."""


@dataclass
class Replay:
    """A recorded game: its frames, what happened, and whether frames were left off."""

    domain: str
    frames: list[Frame]
    outcome: str
    truncated: bool
    moves: int
    """Joint moves (Soccer) or iterations (Pursuit) the whole game took."""
    error: dict[str, Any] | None = None
    """The participant's error that stopped the game, if one did."""

    def as_dict(self) -> dict[str, Any]:
        """The replay as plain data (the result record's ``replay``)."""
        data: dict[str, Any] = {
            "domain": self.domain,
            "frames": self.frames,
            "outcome": self.outcome,
            "truncated": self.truncated,
            "moves": self.moves,
        }
        if self.error is not None:
            data["error"] = self.error
        return data


def replay_rng(seed: int, repetition: int = 0) -> np.random.Generator:
    """The replay's generator for a run's seed (and the repetition whose agent plays)."""
    return np.random.default_rng(np.random.SeedSequence([REPLAY_STREAM, seed, repetition]))


class GreedyPolicy:
    """The trained agent's greedy choices, read from its Trainer's weights in plain Python."""

    def __init__(self, trainer: Trainer) -> None:
        self.trainer = trainer
        self.mode = feature_mode(trainer.spec)
        self.ties_random = trainer.spec.learner.ties_random

    def values(self, learner: int, state: tuple[int, ...]) -> np.ndarray:
        """Q(state, .) of one learner, summed over the weight rows the state activates."""
        q = self.trainer.learners[learner].q
        total = np.zeros(q.shape[1], dtype=np.float64)
        for row in self.rows(self.trainer.domain.encode(state)):
            total += q[row]  # row by row, the compiled loop's order of additions
        return total

    def rows(self, s: int) -> list[int]:
        """The weight rows of state index ``s``: cached as training left them, else asked for."""
        cache, bridge = self.trainer.cache, self.trainer.bridge
        if self.mode == RAW:
            return [s]
        if self.mode == ABSTRACT:
            row = int(cache.row_of[s])
            return [row if row != EMPTY else bridge.abstract(s)]
        offset = int(cache.tile_off[s])
        if offset != EMPTY:
            count = int(cache.tile_pool[offset])
            return [int(r) for r in cache.tile_pool[offset + 1 : offset + 1 + count]]
        return bridge.tile_rows(s)

    def act(self, learner: int, state: tuple[int, ...], rng: np.random.Generator) -> int:
        """The greedy action; ties as the domain breaks them (first, or at random)."""
        vals = self.values(learner, state)
        top = vals.max()
        best = [a for a in range(vals.size) if vals[a] == top]
        if not self.ties_random or len(best) == 1:
            return best[0]
        return best[int(rng.random() * len(best))]


class Recorder:
    """Frames of a game, kept up to a cap."""

    def __init__(self, domain: str, max_frames: int) -> None:
        self.domain, self.max_frames = domain, max_frames
        self.frames: list[Frame] = []
        self.truncated = False

    def add(self, state: Any, **extra: Any) -> None:
        """Keep this position's frame, or note that one was left off."""
        if len(self.frames) < self.max_frames:
            self.frames.append(frame_of(self.domain, state, **extra))
        else:
            self.truncated = True


def play_replay(trainer: Trainer, rng: np.random.Generator, max_frames: int = MAX_FRAMES) -> Replay:
    """One greedy game of the trained agent; a participant's error ends it early, told in it."""
    game = GAMES[trainer.domain.id]
    recorder = Recorder(trainer.domain.id, max_frames)
    try:
        return game(GreedyPolicy(trainer), trainer.spec.options, rng, recorder)
    except HookError as error:
        moves = int(recorder.frames[-1]["t"]) if recorder.frames else 0
        where = f" (line {error.line})" if error.line else ""
        return Replay(
            trainer.domain.id,
            recorder.frames,
            f"the game stopped after {plural(moves, 'move')}: {error.message}{where}",
            recorder.truncated,
            moves,
            error.as_dict(),
        )


def soccer_game(policy: GreedyPolicy, options: Any, rng: np.random.Generator, recorder: Recorder) -> Replay:
    """A greedy soccer game against the hand-coded opponent (SoccerEnv's draws, in order)."""
    avoid = isinstance(options, SoccerOptions) and options.opponent_avoids_collisions
    field = soccer.Field(*soccer.LEARNER_START, *soccer.OPPONENT_START, 1 if rng.random() < 0.5 else 0)
    recorder.add(field.state())
    moves, reward = 0, 0
    action = policy.act(0, field.state(), rng)
    while True:
        opp_action = soccer.opponent_action(field.state(), rng, avoid)
        learner_first = rng.random() < 0.5
        reward = soccer.play_turn(field, action, opp_action, learner_first)
        moves += 1
        recorder.add(
            field.state(),
            t=moves,
            action=action,
            opp_action=opp_action,
            first="me" if learner_first else "opp",
            reward=reward,
        )
        if reward != 0 or moves >= soccer.MAX_MOVES:
            break
        action = policy.act(0, field.state(), rng)
    return Replay(SOCCER_ID, recorder.frames, soccer_outcome(reward, moves), recorder.truncated, moves)


def soccer_outcome(reward: int, moves: int) -> str:
    """The end of a soccer game in plain words."""
    if reward > 0:
        return f"you scored after {plural(moves, 'move')}"
    if reward < 0:
        return f"the opponent scored after {plural(moves, 'move')}"
    return f"draw after {plural(moves, 'move')}: nobody scored"


def pursuit_game(policy: GreedyPolicy, options: Any, rng: np.random.Generator, recorder: Recorder) -> Replay:
    """A greedy pursuit game of both predators (the compiled loop's draws, in order).

    With ``study_timing`` each predator chooses its next action right after its own move, as
    the agent was trained and tested; otherwise both choose from the iteration's end.
    """
    study_timing = isinstance(options, PursuitOptions) and options.study_timing
    env = pursuit.PursuitEnv()
    env.reset(rng=rng)
    prey, predators = env.prey, list(env.predators)
    recorder.add((*predators, prey))
    actions = [policy.act(i, seen_by(i, predators, prey), rng) for i in (0, 1)]
    iterations, caught_by = 0, 0
    while True:
        prey_action = pursuit.prey_action(prey, predators[0], predators[1], rng)
        prey = pursuit.prey_target(prey, prey_action, predators[0], predators[1])
        taken = list(actions)
        for i in (0, 1):
            if move_predator(predators, i, taken[i], prey):
                caught_by = i + 1
                break
            if study_timing:
                actions[i] = policy.act(i, seen_by(i, predators, prey), rng)
        iterations += 1
        recorder.add(
            (*predators, prey),
            t=iterations,
            actions=taken,
            prey_action=prey_action,
            caught_by=caught_by,
            reward=int(caught_by > 0),
        )
        if caught_by or iterations >= pursuit.MAX_ITERATIONS:
            break
        if not study_timing:
            actions = [policy.act(i, seen_by(i, predators, prey), rng) for i in (0, 1)]
    return Replay(
        PURSUIT_ID, recorder.frames, pursuit_outcome(caught_by, iterations), recorder.truncated, iterations
    )


def seen_by(predator: int, predators: list[pursuit.Cell], prey: pursuit.Cell) -> tuple[int, ...]:
    """What predator 0 or 1 observes."""
    return pursuit.observe(predators[predator], predators[1 - predator], prey)


def move_predator(predators: list[pursuit.Cell], i: int, action: int, prey: pursuit.Cell) -> bool:
    """Predator ``i`` moves (PursuitEnv's rules: blocked by the other); True if it caught the prey."""
    target = pursuit.moved(predators[i], action)
    if target == prey:
        predators[i] = target
        return True
    if target != predators[1 - i]:
        predators[i] = target
    return False


def pursuit_outcome(caught_by: int, iterations: int) -> str:
    """The end of a pursuit game in plain words."""
    if caught_by:
        return f"predator {caught_by} caught the prey after {plural(iterations, 'step')}"
    return f"the prey got away: no capture in {plural(iterations, 'step')}"


def plural(count: int, word: str) -> str:
    """``1 move``, ``14 moves``, ``5,000 steps``."""
    return f"{count:,} {word}{'' if count == 1 else 's'}"


Game = Callable[[GreedyPolicy, Any, np.random.Generator, Recorder], Replay]
"""A domain's greedy game (its options type is its own: SoccerOptions, PursuitOptions)."""
GAMES: dict[str, Game] = {SOCCER_ID: soccer_game, PURSUIT_ID: pursuit_game}

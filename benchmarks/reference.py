"""Pure-Python reference implementation of the Soccer and Pursuit procedures.

This is the baseline the compiled engine is benchmarked against (steps per second). It follows
STUDY.md sections 2, 3.1 and 5 with the standard library only: `random`, plain lists and dicts.
"""

from __future__ import annotations

import argparse
import math
import random
import time
from collections.abc import Callable, Iterable
from typing import TypedDict, TypeVar

# Actions shared by both domains: 0 UP (y-1), 1 DOWN (y+1), 2 LEFT (x-1), 3 RIGHT (x+1), 4 STAY.
UP, DOWN, LEFT, RIGHT, STAY = 0, 1, 2, 3, 4
N_ACTIONS = 5
MOVES: list[tuple[int, int]] = [(0, -1), (0, 1), (-1, 0), (1, 0), (0, 0)]
ZEROS: list[float] = [0.0] * N_ACTIONS
Key = TypeVar("Key")

SoccerState = tuple[int, int, int, int, int]
PursuitState = tuple[int, int, int, int]
Similar = Callable[[SoccerState, int], Iterable[tuple[SoccerState, int, float]]]
Shaping = Callable[[PursuitState, int, PursuitState], float]
SoccerQ = dict[SoccerState, list[float]]
PursuitQ = dict[PursuitState, list[float]]


class SoccerResult(TypedDict):
    """What `soccer_test` returns."""

    env_steps: int
    batches: list[float]
    seconds: float
    games: int
    test_games: int


class PursuitResult(TypedDict):
    """What `pursuit_test` returns."""

    env_steps: int
    batches: list[float]
    seconds: float
    games: int


# --------------------------------------------------------------------------------------------
# Soccer (8 x 8): player 0 is the learner (attacks right), player 1 the opponent (attacks left).
# --------------------------------------------------------------------------------------------

SOCCER_SIZE = 8
SOCCER_GOAL_ROWS = (3, 4)
SOCCER_MAX_MOVES = 81
SOCCER_ALPHA = 0.1
SOCCER_GAMMA = 0.9
SOCCER_EPSILON = 0.05


def soccer_reset(rng: random.Random) -> tuple[list[list[int]], int]:
    """Return the start positions and the ball holder (0 learner, 1 opponent)."""
    positions = [[1, 4], [6, 3]]
    ball = 0 if rng.random() < 0.5 else 1
    return positions, ball


def soccer_state(positions: list[list[int]], ball: int) -> SoccerState:
    """Return the learner's state (me_x, me_y, opp_x, opp_y, have_ball)."""
    me, opp = positions
    return (me[0], me[1], opp[0], opp[1], 1 if ball == 0 else 0)


def soccer_phi(state: SoccerState) -> float:
    """Return the built-in shaping potential of a non-terminal state."""
    me_x, me_y, opp_x, opp_y, have_ball = state
    if have_ball:
        distance = min(abs(SOCCER_SIZE - me_x) + abs(row - me_y) for row in SOCCER_GOAL_ROWS)
        return 1.0 / distance
    return -(abs(me_x - opp_x) + abs(me_y - opp_y)) / 15.0


def soccer_opponent_action(state: SoccerState, rng: random.Random) -> int:
    """Return the hand-coded opponent's action in the learner's state."""
    me_x, me_y, opp_x, opp_y, have_ball = state
    if not have_ball:
        target_row = rng.choice(SOCCER_GOAL_ROWS)
        if target_row < opp_y:
            return UP
        if target_row > opp_y:
            return DOWN
        return LEFT
    if me_y < opp_y:
        return UP
    if me_y > opp_y:
        return DOWN
    return RIGHT if me_x > opp_x else LEFT


def soccer_scores(positions: list[list[int]], ball: int, player: int, action: int) -> bool:
    """Return whether this move by `player` carries the ball into its attacking goal."""
    x, y = positions[player]
    if ball != player or y not in SOCCER_GOAL_ROWS:
        return False
    if player == 0:
        return x == SOCCER_SIZE - 1 and action == RIGHT
    return x == 0 and action == LEFT


def soccer_execute(positions: list[list[int]], ball: int, player: int, action: int) -> int:
    """Carry out one player's (non-scoring) move in place and return the new ball holder."""
    dx, dy = MOVES[action]
    x, y = positions[player]
    nx, ny = x + dx, y + dy
    if not (0 <= nx < SOCCER_SIZE and 0 <= ny < SOCCER_SIZE):
        return ball
    other = 1 - player
    if [nx, ny] == positions[other]:
        return other if ball == player else ball
    positions[player] = [nx, ny]
    return ball


def soccer_joint_move(
    positions: list[list[int]], ball: int, actions: list[int], rng: random.Random
) -> tuple[int, float, bool]:
    """Execute both moves in random order; return (ball holder, learner reward, goal)."""
    order = [0, 1] if rng.random() < 0.5 else [1, 0]
    for player in order:
        if soccer_scores(positions, ball, player, actions[player]):
            return ball, (1.0 if player == 0 else -1.0), True
        ball = soccer_execute(positions, ball, player, actions[player])
    return ball, 0.0, False


def soccer_choose(q: SoccerQ, state: SoccerState, epsilon: float, rng: random.Random) -> int:
    """Epsilon-greedy choice; ties go to the first maximum."""
    if epsilon > 0.0 and rng.random() < epsilon:
        return rng.randrange(N_ACTIONS)
    values = q.get(state, ZEROS)
    return values.index(max(values))


def q_add(q: dict[Key, list[float]], state: Key, action: int, amount: float) -> None:
    """Add `amount` to Q(state, action), creating the row of zeros if needed."""
    row = q.get(state)
    if row is None:
        row = [0.0] * N_ACTIONS
        q[state] = row
    row[action] += amount


def soccer_update(
    q: SoccerQ,
    transition: tuple[SoccerState, int, float, SoccerState, bool],
    similar: Similar | None,
) -> None:
    """One-step Q (or QS) update with the built-in potential shaping."""
    state, action, reward, next_state, goal = transition
    next_phi = 0.0 if goal else soccer_phi(next_state)
    shaped = reward + SOCCER_GAMMA * next_phi - soccer_phi(state)
    bootstrap = 0.0 if goal else SOCCER_GAMMA * max(q.get(next_state, ZEROS))
    delta = shaped + bootstrap - q.get(state, ZEROS)[action]
    q_add(q, state, action, SOCCER_ALPHA * delta)
    if similar is None:
        return
    for other_state, other_action, sigma in similar(state, action):
        if sigma > 0.0:
            q_add(q, other_state, other_action, SOCCER_ALPHA * sigma * delta)


def soccer_game(q: SoccerQ, rng: random.Random, learn: bool, similar: Similar | None) -> tuple[float, int]:
    """Play one game; return (learner's outcome +1/-1/0, joint moves played)."""
    positions, ball = soccer_reset(rng)
    epsilon = SOCCER_EPSILON if learn else 0.0
    for move in range(1, SOCCER_MAX_MOVES + 1):
        state = soccer_state(positions, ball)
        actions = [soccer_choose(q, state, epsilon, rng), soccer_opponent_action(state, rng)]
        ball, reward, goal = soccer_joint_move(positions, ball, actions, rng)
        if learn:
            next_state = soccer_state(positions, ball)
            soccer_update(q, (state, actions[0], reward, next_state, goal), similar)
        if goal:
            return reward, move
    return 0.0, SOCCER_MAX_MOVES


def winning_ratio(wins: int, losses: int) -> float:
    """Return wins / decided games (0 when no game was decided)."""
    decided = wins + losses
    return wins / decided if decided else 0.0


def soccer_test(
    similar: Similar | None = None,
    seed: int = 0,
    train_games: int = 1000,
    batch: int = 50,
    test_games: int = 10000,
    max_seconds: float | None = None,
) -> SoccerResult:
    """Run the Soccer participant test: train, and test greedily after every batch."""
    rng = random.Random(seed)
    q: SoccerQ = {}
    start = time.perf_counter()
    steps, played, tested = 0, 0, 0
    batches: list[float] = []

    def out_of_time() -> bool:
        return max_seconds is not None and time.perf_counter() - start > max_seconds

    while played < train_games and not out_of_time():
        _, moves = soccer_game(q, rng, True, similar)
        steps += moves
        played += 1
        if played % batch:
            continue
        wins, losses = 0, 0
        for _ in range(test_games):
            outcome, moves = soccer_game(q, rng, False, None)
            steps += moves
            tested += 1
            wins += int(outcome > 0)
            losses += int(outcome < 0)
            if out_of_time():
                break
        batches.append(winning_ratio(wins, losses))
    seconds = time.perf_counter() - start
    return {"env_steps": steps, "batches": batches, "seconds": seconds, "games": played, "test_games": tested}


# --------------------------------------------------------------------------------------------
# Pursuit (20 x 20): positions[0] and positions[1] are the predators, positions[2] the prey.
# --------------------------------------------------------------------------------------------

PURSUIT_SIZE = 20
PURSUIT_MAX_ITERATIONS = 5000
PURSUIT_ALPHA = 0.1 / 32
PURSUIT_GAMMA = 0.9
PURSUIT_EPSILON = 0.1
PREY_RANDOM = 0.2
PURSUIT_BATCH = 100
PREY = 2


def pursuit_reset(rng: random.Random) -> list[list[int]]:
    """Place both predators and the prey on distinct random cells."""
    cells = rng.sample(range(PURSUIT_SIZE * PURSUIT_SIZE), 3)
    return [[cell % PURSUIT_SIZE, cell // PURSUIT_SIZE] for cell in cells]


def pursuit_state(positions: list[list[int]], predator: int) -> PursuitState:
    """Return a predator's state: offsets of itself to the other predator and to the prey."""
    x, y = positions[predator]
    ox, oy = positions[1 - predator]
    px, py = positions[PREY]
    return (x - ox, y - oy, x - px, y - py)


def pursuit_target(position: list[int], action: int) -> list[int] | None:
    """Return the cell a move leads to, or None if it leaves the grid."""
    dx, dy = MOVES[action]
    nx, ny = position[0] + dx, position[1] + dy
    if 0 <= nx < PURSUIT_SIZE and 0 <= ny < PURSUIT_SIZE:
        return [nx, ny]
    return None


def prey_result(positions: list[list[int]], action: int) -> list[int]:
    """Return where the prey ends up after `action` (off-grid or occupied moves cancelled)."""
    target = pursuit_target(positions[PREY], action)
    if target is None or target in (positions[0], positions[1]):
        return positions[PREY]
    return target


def prey_action(positions: list[list[int]], rng: random.Random) -> int:
    """Random with prob 0.2, else maximise the summed Euclidean distance to both predators."""
    if rng.random() < PREY_RANDOM:
        return rng.randrange(N_ACTIONS)
    scores = []
    for action in range(N_ACTIONS):
        x, y = prey_result(positions, action)
        scores.append(sum(math.hypot(x - px, y - py) for px, py in positions[:2]))
    best = max(scores)
    return rng.choice([a for a in range(N_ACTIONS) if scores[a] == best])


def pursuit_choose(q: PursuitQ, state: PursuitState, epsilon: float, rng: random.Random) -> int:
    """Epsilon-greedy choice; ties broken at random."""
    if epsilon > 0.0 and rng.random() < epsilon:
        return rng.randrange(N_ACTIONS)
    values = q.get(state, ZEROS)
    best = max(values)
    return rng.choice([a for a in range(N_ACTIONS) if values[a] == best])


def pursuit_iteration(positions: list[list[int]], actions: list[int], rng: random.Random) -> bool:
    """Move prey, predator 1, predator 2 in place; return True on capture."""
    positions[PREY] = prey_result(positions, prey_action(positions, rng))
    for predator in (0, 1):
        target = pursuit_target(positions[predator], actions[predator])
        if target is None:
            continue
        if target == positions[PREY]:
            positions[predator] = target
            return True
        if target != positions[1 - predator]:
            positions[predator] = target
    return False


def pursuit_update(
    q: PursuitQ,
    transition: tuple[PursuitState, int, float, PursuitState, bool],
    shaping: Shaping | None,
) -> None:
    """One-step Q update of one predator, with the optional shaping added to the reward."""
    state, action, reward, next_state, caught = transition
    if shaping is not None:
        reward += shaping(state, action, next_state)
    bootstrap = 0.0 if caught else PURSUIT_GAMMA * max(q.get(next_state, ZEROS))
    delta = reward + bootstrap - q.get(state, ZEROS)[action]
    q_add(q, state, action, PURSUIT_ALPHA * delta)


def pursuit_game(tables: list[PursuitQ], rng: random.Random, shaping: Shaping | None) -> int:
    """Play and learn one episode; return the number of iterations."""
    positions = pursuit_reset(rng)
    for iteration in range(1, PURSUIT_MAX_ITERATIONS + 1):
        states = [pursuit_state(positions, i) for i in (0, 1)]
        actions = [pursuit_choose(tables[i], states[i], PURSUIT_EPSILON, rng) for i in (0, 1)]
        caught = pursuit_iteration(positions, actions, rng)
        reward = 1.0 if caught else 0.0
        for i in (0, 1):
            next_state = pursuit_state(positions, i)
            pursuit_update(tables[i], (states[i], actions[i], reward, next_state, caught), shaping)
        if caught:
            return iteration
    return PURSUIT_MAX_ITERATIONS


def pursuit_test(
    shaping: Shaping | None = None,
    seed: int = 0,
    games: int = 100000,
    max_seconds: float | None = None,
) -> PursuitResult:
    """Run the Pursuit participant test: mean steps of each 100-game learning batch."""
    rng = random.Random(seed)
    tables: list[PursuitQ] = [{}, {}]
    start = time.perf_counter()
    steps, played, batch_steps = 0, 0, 0
    batches: list[float] = []
    while played < games:
        if max_seconds is not None and time.perf_counter() - start > max_seconds:
            break
        iterations = pursuit_game(tables, rng, shaping)
        steps += iterations
        batch_steps += iterations
        played += 1
        if played % PURSUIT_BATCH == 0:
            batches.append(batch_steps / PURSUIT_BATCH)
            batch_steps = 0
    seconds = time.perf_counter() - start
    return {"env_steps": steps, "batches": batches, "seconds": seconds, "games": played}


# --------------------------------------------------------------------------------------------
# Command line: steps per second of each procedure within a time budget.
# --------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> None:
    """Print the steps per second of the reference procedures."""
    parser = argparse.ArgumentParser(description="Pure-Python reference benchmark.")
    parser.add_argument("domain", nargs="?", choices=["soccer", "pursuit", "both"], default="both")
    parser.add_argument("--seconds", type=float, default=10.0, help="time budget per domain")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.domain in ("soccer", "both"):
        soccer = soccer_test(seed=args.seed, max_seconds=args.seconds)
        rate = soccer["env_steps"] / soccer["seconds"]
        print(
            f"soccer:  {rate:,.0f} steps/s ({soccer['env_steps']:,} steps, "
            f"{soccer['games']} training + {soccer['test_games']} test games)"
        )
    if args.domain in ("pursuit", "both"):
        pursuit = pursuit_test(seed=args.seed, max_seconds=args.seconds)
        rate = pursuit["env_steps"] / pursuit["seconds"]
        print(f"pursuit: {rate:,.0f} steps/s ({pursuit['env_steps']:,} steps, {pursuit['games']} games)")


if __name__ == "__main__":
    main()

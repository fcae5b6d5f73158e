"""The engine's benchmark: speed of the participant tests, overheads, memory, compile wait.

Every ratio is measured in the same run, on one core. Run ``sasslab bench`` (or with
``--quick`` for a smoke test that scales the games down).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from app.rl.agents.config import AgentSpec
from app.rl.domains.registry import DomainSpec, get_domain
from app.rl.engine import Trainer, native_hooks
from app.rl.hooks import Hooks, load_hooks
from app.rl.training import Procedure, RunResult, get_procedure, run_procedure
from benchmarks import reference

SOCCER_SIMILAR = '''
from app.rl.domains.soccer import in_bounds, mirror, mirror_action

def similar(state, action):
    """Both players shifted together (sigma 0.5 ** distance) and the mirror: about 10 pairs."""
    me_x, me_y, opp_x, opp_y, ball = state
    pairs = [(mirror(state), mirror_action(action), 1.0)]
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1), (2, 0), (-2, 0), (0, 2), (0, -2),
                   (1, 1), (-1, -1), (1, -1), (-1, 1)):
        moved = (me_x + dx, me_y + dy, opp_x + dx, opp_y + dy, ball)
        if in_bounds(moved[0], moved[1]) and in_bounds(moved[2], moved[3]):
            pairs.append((moved, action, 0.5 ** (abs(dx) + abs(dy))))
    return pairs
'''

PURSUIT_SHAPING = '''
def shaping(state, action, next_state):
    """Move toward the prey: reward a shorter Manhattan distance to it."""
    before = abs(state[2]) + abs(state[3])
    after = abs(next_state[2]) + abs(next_state[3])
    return 0.1 * (before - after)
'''

PURSUIT_SIMILAR = '''
from app.rl.domains.pursuit import is_state, mirror_x, mirror_y, rotate, rotate_action
from app.rl.domains.pursuit import MIRROR_X_ACTION, MIRROR_Y_ACTION

def similar(state, action):
    """Rotations and mirrors of the state with the matching action: about 12 pairs."""
    pairs = []
    for turns in (1, 2, 3):
        pairs.append((rotate(state, turns), rotate_action(action, turns), 0.8))
    pairs.append((mirror_x(state), MIRROR_X_ACTION[action], 0.8))
    pairs.append((mirror_y(state), MIRROR_Y_ACTION[action], 0.8))
    ox, oy, px, py = state
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, -1), (1, -1)):
        moved = (ox + dx, oy + dy, px, py)
        if is_state(moved):
            pairs.append((moved, action, 0.3))
    return pairs
'''

Log = Callable[..., None]


def timed_run(
    domain: DomainSpec,
    condition: str,
    source: str | None,
    procedure: Procedure,
    seed: int = 0,
    precompile: bool = False,
) -> RunResult:
    """One repetition of a procedure with an inline participant file.

    The participant's functions are compiled inside the timed run (a participant waits
    for that too) unless ``precompile`` asks to measure the steps alone.
    """
    hooks: Hooks | None = load_hooks(source, condition, domain.rules) if source else None
    if hooks and precompile:
        native_hooks(hooks, domain)
    spec = AgentSpec(condition, domain.learner, domain.default_options())
    return run_procedure(domain, spec, hooks, procedure, seed, repetitions=1)


def steady_cost(domain: DomainSpec, condition: str, source: str | None, games: int) -> float:
    """Seconds per training step once the participant's answers are cached.

    The first ``games`` fill the cache; the next ``games`` are timed. On Soccer the functions
    stay in Python, and their few thousand first calls would swamp a short run's steps.
    """
    hooks = load_hooks(source, condition, domain.rules) if source else None
    trainer = Trainer(
        domain,
        AgentSpec(condition, domain.learner, domain.default_options()),
        hooks,
        np.random.default_rng(0),
    )
    trainer.play(games, learning=True)
    steps, started = trainer.env_steps, time.perf_counter()
    trainer.play(games, learning=True)
    return (time.perf_counter() - started) / (trainer.env_steps - steps)


def cost_ratio(slow: RunResult, fast: RunResult) -> float:
    """Seconds per environment step of one run over another's."""
    return (slow.seconds / slow.env_steps) / (fast.seconds / fast.env_steps)


def rate(result: RunResult) -> float:
    """Environment steps per second."""
    return result.env_steps / result.seconds


def soccer_figures(quick: bool, log: Log) -> dict[str, Any]:
    """Soccer participant test: Q, and QS with about 10 similar pairs."""
    domain = get_domain("soccer")
    procedure = get_procedure(domain, "test")
    if quick:
        procedure = Procedure(name="test", train_games=200, batch_games=50, test_games=1000)
    q = timed_run(domain, "Q", None, procedure)
    qs = timed_run(domain, "QS", SOCCER_SIMILAR, procedure)
    games = 2000 if not quick else 200
    qs_cost = steady_cost(domain, "QS", SOCCER_SIMILAR, games) / steady_cost(domain, "Q", None, games)
    budget = 3.0 if quick else 10.0
    ref = reference.soccer_test(
        seed=0,
        train_games=procedure.train_games,
        batch=procedure.batch_games,
        test_games=procedure.test_games,
        max_seconds=budget,
    )
    ref_rate = ref["env_steps"] / ref["seconds"]
    figures = {
        "q_seconds": q.seconds,
        "q_steps_per_s": rate(q),
        "qs_seconds": qs.seconds,
        "qs_training_cost_per_step_vs_q": qs_cost,
        "reference_steps_per_s": ref_rate,
        "speedup_vs_reference": rate(q) / ref_rate,
    }
    log(
        f"soccer test: Q {q.seconds:.2f} s ({rate(q) / 1e6:.1f} M steps/s), QS (~10 pairs) "
        f"{qs.seconds:.2f} s (its functions in Python), training cost per step x{qs_cost:.2f} "
        f"of Q once its answers are cached; pure Python {ref_rate / 1e6:.2f} M steps/s: "
        f"x{figures['speedup_vs_reference']:.0f}"
    )
    return figures


def pursuit_figures(quick: bool, log: Log) -> dict[str, Any]:
    """Pursuit participant test: Q, QR toward the prey, QS cost per step against Q."""
    domain = get_domain("pursuit")
    procedure = get_procedure(domain, "test")
    if quick:
        procedure = Procedure(name="test", train_games=2000, batch_games=100, test_games=0)
    q = timed_run(domain, "Q", None, procedure)
    qr = timed_run(domain, "QR", PURSUIT_SHAPING, procedure)
    short = Procedure(name="cost", train_games=500 if quick else 3000, batch_games=100, test_games=0)
    q_short = timed_run(domain, "Q", None, short)
    qs_short = timed_run(domain, "QS", PURSUIT_SIMILAR, short, precompile=True)
    # the study's timing: 10,000 training games
    study = Procedure(name="study", train_games=10_000, batch_games=100, test_games=0)
    q_study = timed_run(domain, "Q", None, study)
    qs_study = timed_run(domain, "QS", PURSUIT_SIMILAR, study)
    qs_test = timed_run(domain, "QS", PURSUIT_SIMILAR, procedure)
    ref = reference.pursuit_test(seed=0, games=procedure.train_games, max_seconds=3.0 if quick else 10.0)
    ref_rate = ref["env_steps"] / ref["seconds"]
    qs_cost = cost_ratio(qs_short, q_short)
    figures = {
        "q_seconds": q.seconds,
        "q_env_steps": q.env_steps,
        "q_steps_per_s": rate(q),
        "qr_seconds": qr.seconds,
        "qr_env_steps": qr.env_steps,
        "qr_hook_calls": qr.hook_calls,
        "qs_cost_per_step_vs_q": qs_cost,
        "q_10000_games_seconds": q_study.seconds,
        "qs_10000_games_seconds": qs_study.seconds,
        "qs_test_seconds": qs_test.seconds,
        "qs_pairs_per_step": qs_short.q_updates / max(qs_short.env_steps, 1) / 2,
        "reference_steps_per_s": ref_rate,
        "speedup_vs_reference": rate(q) / ref_rate,
    }
    log(
        f"pursuit test: Q {q.seconds:.1f} s for {q.env_steps / 1e6:.1f} M iterations "
        f"({rate(q) / 1e6:.2f} M/s); QR toward prey {qr.seconds:.2f} s "
        f"({qr.env_steps / 1e6:.2f} M iterations, {qr.hook_calls:,} hook calls); "
        f"QS/Q cost per step x{qs_cost:.2f}; 10,000 games Q {q_study.seconds:.2f} s, QS "
        f"{qs_study.seconds:.2f} s; QS participant test {qs_test.seconds:.2f} s; "
        f"pure Python {ref_rate / 1e3:.0f} k/s: "
        f"x{figures['speedup_vs_reference']:.0f}"
    )
    return figures


FRESH_PROCESS = """
import json, sys, time
started = time.perf_counter()
import numpy as np
from app.rl.agents.config import AgentSpec
from app.rl.domains.registry import get_domain
from app.rl.engine import Trainer
imported = time.perf_counter()
domain = get_domain("pursuit")
trainer = Trainer(domain, AgentSpec("Q", domain.learner, domain.default_options()), None,
                  np.random.default_rng(0))
trainer.play(1, learning=True)
first = time.perf_counter()
trainer.play(int(sys.argv[1]), learning=True)
# VmHWM, not ru_maxrss: the latter carries the parent's peak across fork and exec.
status = dict(line.split(":", 1) for line in open("/proc/self/status"))
peak = int(status["VmHWM"].split()[0]) / 1024
print(json.dumps({"import_s": imported - started, "first_game_s": first - imported,
                  "peak_mb": peak}))
"""


def fresh_process_figures(quick: bool, log: Log) -> dict[str, Any]:
    """Compile wait of the first game in a new process, and the peak memory of a Pursuit run."""
    games = "500" if quick else "5000"
    out = subprocess.run(
        [sys.executable, "-c", FRESH_PROCESS, games], check=True, capture_output=True, text=True
    )
    figures: dict[str, Any] = json.loads(out.stdout)
    log(
        f"fresh process: import {figures['import_s']:.2f} s, first game (cache load) "
        f"{figures['first_game_s']:.2f} s, peak memory of a Pursuit run "
        f"{figures['peak_mb']:.0f} MB"
    )
    return figures


def evaluation_figures(log: Log) -> dict[str, Any]:
    """One repetition of the Pursuit final evaluation (200,000 games, 20 greedy tests)."""
    domain = get_domain("pursuit")
    result = timed_run(domain, "Q", None, get_procedure(domain, "evaluate"))
    log(
        f"pursuit evaluation, one repetition: {result.seconds:.0f} s, average "
        f"{result.average:.1f}, asymptotic {result.asymptotic:.1f}"
    )
    return {
        "seconds": result.seconds,
        "average": result.average,
        "asymptotic": result.asymptotic,
        "env_steps": result.env_steps,
    }


def run_benchmarks(quick: bool = False, evaluation: bool = False, log: Log = print) -> dict[str, Any]:
    """Every figure of the README's benchmark table."""
    started = time.perf_counter()
    figures: dict[str, Any] = {
        "soccer": soccer_figures(quick, log),
        "pursuit": pursuit_figures(quick, log),
        "fresh_process": fresh_process_figures(quick, log),
    }
    if evaluation:
        figures["pursuit_evaluation"] = evaluation_figures(log)
    figures["seconds"] = time.perf_counter() - started
    return figures

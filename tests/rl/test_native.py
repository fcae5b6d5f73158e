"""Compiled participant functions: what compiles, and that it changes nothing but speed."""

from pathlib import Path

import numpy as np
import pytest

from app.rl.agents import kernels
from app.rl.agents.config import PURSUIT_TILES_LEARNER, AgentSpec
from app.rl.agents.tables import TILE_CAPACITY
from app.rl.domains.registry import get_domain
from app.rl.engine import Trainer, native_hooks
from app.rl.hooks import HookError, load_hooks
from app.rl.native import FaultWatch
from app.rl.training import Procedure, run_procedure

EARLY_RETURN = """
from app.rl.domains.pursuit import is_state, mirror_x, MIRROR_X_ACTION

def similar(state, action):
    if state[2] == 0 and state[3] == 0:
        return []
    pairs = []
    flipped = mirror_x(state)
    if is_state(flipped):
        pairs.append((flipped, MIRROR_X_ACTION[action], 0.9))
    return pairs
"""

RAISES_SOMETIMES = """
def similar(state, action):
    if state == (1, 1, 1, 1):
        raise ValueError("not this one")
    return [((0, 0, 1, 1), action, 0.5)]
"""

GLOBAL_LIST = """
STEPS = [(1, 0), (0, 1)]

def shaping(state, action, next_state):
    total = 0.0
    for dx, dy in STEPS:
        total += dx * state[2] + dy * state[3]
    return total / 100.0
"""


def pursuit():
    return get_domain("pursuit")


def test_empty_list_returns_compile():
    hooks = load_hooks(EARLY_RETURN, "QS", pursuit().rules)
    native = native_hooks(hooks, pursuit())
    assert "similar" in native.addresses, native.reasons


def test_global_lists_compile():
    hooks = load_hooks(GLOBAL_LIST, "QR", pursuit().rules)
    native = native_hooks(hooks, pursuit())
    assert "shaping" in native.addresses, native.reasons


@pytest.mark.parametrize(("condition", "source"), [("QS", EARLY_RETURN), ("QR", GLOBAL_LIST)])
def test_compiled_and_python_paths_give_the_same_curve(condition, source):
    domain = pursuit()
    spec = AgentSpec(condition, domain.learner, domain.default_options())
    procedure = Procedure(name="t", train_games=300, batch_games=100, test_games=0)
    curves = []
    for compiled in (True, False):
        hooks = load_hooks(source, condition, domain.rules)
        result = run_procedure(domain, spec, hooks, procedure, seed=5, compiled_hooks=compiled)
        curves.append(result.curves)
        assert (hooks.calls == 0) == compiled  # the compiled path never calls Python
    assert curves[0] == curves[1]


def test_a_compiled_function_that_raises_reports_the_participants_line():
    domain = pursuit()
    hooks = load_hooks(RAISES_SOMETIMES, "QS", domain.rules)
    assert "similar" in native_hooks(hooks, domain).addresses
    spec = AgentSpec("QS", domain.learner, domain.default_options())
    from app.rl.engine import Trainer

    trainer = Trainer(domain, spec, hooks, np.random.default_rng(0))
    # The raising input, given straight to one update.
    with pytest.raises(HookError) as caught:
        from app.rl.agents import kernels

        learner, cache = trainer.learners[0], trainer.cache
        s = domain.encode((1, 1, 1, 1))
        with FaultWatch():
            status = kernels.td_update(
                learner,
                cache,
                trainer.cfg,
                trainer.par,
                s,
                0,
                0.0,
                s,
                False,
                trainer.scratch_vals,
                trainer.scratch_rows,
                trainer.bridge.addresses,
            )
        assert status == kernels.FAILED
        raise trainer.bridge.explain_fault(cache.fault)
    assert caught.value.kind == "exception"
    assert caught.value.line == 4
    assert "not this one" in caught.value.message


BRYS_TILES = (
    Path(__file__).resolve().parents[2] / "study_assets/reference/pursuit/qa_tiles_brys.py"
).read_text()

INTEGER_TILES = """
def tiles(state):
    return [1000 + state[2] // 4 * 10 + state[3] // 4, state[0] // 10]
"""

STRING_TILES = """
def tiles(state):
    return ["near" if abs(state[2]) + abs(state[3]) < 4 else "far", str(state[0] // 10)]
"""

TILES_RAISE_SOMETIMES = """
def tiles(state):
    if state == (1, 1, 1, 1):
        raise ValueError("not this one")
    return [(0, state[2] // 5, state[3] // 5)]
"""

MANY_TILES = """
def tiles(state):
    return [(t, state[2] // 2, state[3] // 2, state[0], state[1]) for t in range(200)]
"""

GENERATOR_SHAPING = """
GOALS = (3, 4)

def closest(state):
    return min(abs(state[3] - goal) for goal in GOALS)

def shaping(state, action, next_state):
    return 0.1 * (closest(state) - closest(next_state))
"""


def tile_spec(domain):
    return AgentSpec("QA", PURSUIT_TILES_LEARNER, domain.default_options(), tile_coding=True)


@pytest.mark.parametrize("source", [BRYS_TILES, INTEGER_TILES])
def test_tiles_compile_and_give_the_python_curve(source):
    domain = pursuit()
    procedure = Procedure(name="t", train_games=200, batch_games=100, test_games=0)
    curves = []
    for compiled in (True, False):
        hooks = load_hooks(source, "QA", domain.rules, tile_coding=True)
        if compiled:
            assert "tiles" in native_hooks(hooks, domain).addresses, native_hooks(hooks, domain).reasons
        result = run_procedure(domain, tile_spec(domain), hooks, procedure, seed=3, compiled_hooks=compiled)
        curves.append(result.curves)
        assert (hooks.calls == 0) == compiled
    assert curves[0] == curves[1]


def test_tiles_numba_cannot_number_stay_in_python():
    domain = pursuit()
    hooks = load_hooks(STRING_TILES, "QA", domain.rules, tile_coding=True)
    native = native_hooks(hooks, domain)
    assert "tiles" not in native.addresses and "tiles" in native.reasons


def test_compiled_tiles_that_raise_report_the_participants_line():
    domain = pursuit()
    hooks = load_hooks(TILES_RAISE_SOMETIMES, "QA", domain.rules, tile_coding=True)
    assert "tiles" in native_hooks(hooks, domain).addresses
    trainer = Trainer(domain, tile_spec(domain), hooks, np.random.default_rng(0))
    s = domain.encode((1, 1, 1, 1))
    with FaultWatch():
        n = kernels.active_rows(trainer.cache, trainer.cfg, s, trainer.scratch_rows, trainer.bridge.addresses)
    assert n == -1
    error = trainer.bridge.explain_fault(trainer.cache.fault)
    assert (error.kind, error.line) == ("exception", 4)


def test_compiled_tiles_past_the_capacity_are_a_limit_error():
    domain = pursuit()
    hooks = load_hooks(MANY_TILES, "QA", domain.rules, tile_coding=True)
    assert "tiles" in native_hooks(hooks, domain).addresses
    with pytest.raises(HookError) as caught:
        Trainer(domain, tile_spec(domain), hooks, np.random.default_rng(0)).play(2000, learning=True)
    assert caught.value.kind == "limit"
    assert str(TILE_CAPACITY) in caught.value.message


def test_min_over_a_generator_in_a_helper_compiles():
    domain = pursuit()
    hooks = load_hooks(GENERATOR_SHAPING, "QR", domain.rules)
    native = native_hooks(hooks, domain)
    assert "shaping" in native.addresses, native.reasons

"""Compiled participant functions: what compiles, and that it changes nothing but speed."""

import numpy as np
import pytest

from app.rl.agents.config import AgentSpec
from app.rl.domains.registry import get_domain
from app.rl.engine import native_hooks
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

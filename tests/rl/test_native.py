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


# Tile coding: the participant's tiles compiled, numbering the keys as the Python bridge does.
INTEGER_TILES = """
def tiles(state):
    dx, dy = state[2], state[3]
    return [dx // 4 + 10, 100 + dy // 4, 200 + (dx + dy) // 6, 100 + dy // 4]
"""

RAISES_IN_TILES = """
def tiles(state):
    if state[2] == 3 and state[3] == 3:
        raise ValueError("no tile here")
    return [(state[2] // 5, state[3] // 5)]
"""

FLOAT_TILES = """
def tiles(state):
    return [(state[2] / 5.0, 1.0)]
"""

MANY_TILES = """
def tiles(state):
    return [(state[0], state[1], state[2], state[3], k) for k in range(256)]
"""


def tiles_spec(domain):
    from app.rl.agents.config import PURSUIT_TILES_LEARNER

    return AgentSpec("QA", PURSUIT_TILES_LEARNER, domain.default_options(), tile_coding=True)


def tile_hooks(source):
    return load_hooks(source, "QA", pursuit().rules, tile_coding=True)


def reference_source(name):
    from pathlib import Path

    return (Path(__file__).parents[2] / "study_assets" / "reference" / "pursuit" / name).read_text()


@pytest.mark.parametrize("source", [reference_source("qa_tiles_brys.py"), INTEGER_TILES])
def test_compiled_tiles_give_the_python_curve_and_call_no_python(source):
    domain = pursuit()
    procedure = Procedure(name="t", train_games=200, batch_games=50, test_games=20)
    curves, updates = [], []
    for compiled in (True, False):
        hooks = tile_hooks(source)
        result = run_procedure(domain, tiles_spec(domain), hooks, procedure, seed=3, compiled_hooks=compiled)
        curves.append(result.curves)
        updates.append(result.q_updates)
        assert (hooks.calls == 0) == compiled
    assert curves[0] == curves[1]
    assert updates[0] == updates[1]


def test_two_trainers_of_one_file_keep_their_own_tile_numbering():
    from app.rl.engine import Trainer

    domain = pursuit()
    hooks = tile_hooks(reference_source("qa_tiles_brys.py"))
    alone = Trainer(domain, tiles_spec(domain), hooks, np.random.default_rng(1))
    expected = [alone.play(20, learning=True) for _ in range(3)]
    first = Trainer(domain, tiles_spec(domain), hooks, np.random.default_rng(1))
    second = Trainer(domain, tiles_spec(domain), hooks, np.random.default_rng(2))
    for batch in expected:
        second.play(20, learning=True)  # a second numbering in between must not leak into the first
        assert first.play(20, learning=True).tolist() == batch.tolist()


def test_a_compiled_tiles_that_raises_reports_the_participants_line():
    domain = pursuit()
    hooks = tile_hooks(RAISES_IN_TILES)
    assert "tiles" in native_hooks(hooks, domain).addresses
    procedure = Procedure(name="t", train_games=2000, batch_games=100, test_games=0)
    with pytest.raises(HookError) as caught:
        run_procedure(domain, tiles_spec(domain), hooks, procedure, seed=0)
    assert (caught.value.kind, caught.value.line) == ("exception", 4)
    assert "no tile here" in caught.value.message


@pytest.mark.parametrize("compiled", [True, False])
def test_too_many_tiles_is_the_same_limit_error_on_both_paths(compiled):
    domain = pursuit()
    hooks = tile_hooks(MANY_TILES)
    assert "tiles" in native_hooks(hooks, domain).addresses
    procedure = Procedure(name="t", train_games=200, batch_games=100, test_games=0)
    with pytest.raises(HookError) as caught:
        run_procedure(domain, tiles_spec(domain), hooks, procedure, seed=0, compiled_hooks=compiled)
    assert caught.value.kind == "limit"
    assert "distinct tiles" in caught.value.message


def test_tile_keys_that_are_not_integers_stay_in_python_and_say_why():
    native = native_hooks(tile_hooks(FLOAT_TILES), pursuit())
    assert "tiles" not in native.addresses
    assert "tile keys of type" in native.reasons["tiles"]


def test_soccer_functions_stay_in_python():
    """Soccer asks its hooks a few thousand times: compiling them would cost more than it saves."""
    from app.rl.engine import Trainer

    domain = get_domain("soccer")
    source = "def shaping(state, action, next_state):\n    return 0.1 * state[4]\n"
    hooks = load_hooks(source, "QR", domain.rules)
    spec = AgentSpec("QR", domain.learner, domain.default_options())
    trainer = Trainer(domain, spec, hooks, np.random.default_rng(0))
    trainer.play(5, learning=True)
    assert trainer.bridge.native is None
    assert hooks.calls > 0

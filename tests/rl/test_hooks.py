"""The participant's functions: every HookError kind, with the line it names."""

from __future__ import annotations

import signal
import textwrap
import time

import numpy as np
import pytest

from app.rl.agents.config import PURSUIT_LEARNER, SOCCER_LEARNER, AgentSpec, PursuitOptions
from app.rl.domains.registry import PURSUIT, SOCCER
from app.rl.engine import Trainer
from app.rl.hooks import HookError, check_source, load_hooks

START = (1, 4, 6, 3, 1)


def src(text: str) -> str:
    return textwrap.dedent(text).lstrip("\n")


def line_of(source: str, marker: str) -> int:
    """1-based line of the only line containing ``marker``."""
    lines = [i for i, line in enumerate(source.splitlines(), 1) if marker in line]
    assert len(lines) == 1, marker
    return lines[0]


def load(source: str, condition: str, domain=SOCCER):
    return load_hooks(source, condition, domain.rules)


def error_of(call) -> HookError:
    with pytest.raises(HookError) as info:
        call()
    return info.value


# --- static checks ---------------------------------------------------------------------


def test_syntax_error_names_its_line():
    source = src("""
        import math

        def similar(state, action):
            return [(state, action 0.5)]  # BAD
    """)
    for call in (lambda: check_source(source, "QS"), lambda: load(source, "QS")):
        error = error_of(call)
        assert error.kind == "syntax"
        assert error.line == line_of(source, "# BAD")
        assert "line 4" in str(error)


def test_indentation_error_is_a_syntax_error():
    source = "def shaping(state, action, next_state):\nreturn 0.0\n"
    error = error_of(lambda: check_source(source, "QR"))
    assert (error.kind, error.line) == ("syntax", 2)


@pytest.mark.parametrize(
    ("condition", "name"),
    [("QA", "abstract"), ("QR", "shaping"), ("QS", "similar"), ("QRS", "shaping"), ("QRS", "similar")],
)
def test_missing_function(condition, name):
    others = {
        "abstract": "def abstract(state):\n    return state\n",
        "shaping": "def shaping(state, action, next_state):\n    return 0.0\n",
        "similar": "def similar(state, action):\n    return []\n",
    }
    source = "".join(body for key, body in others.items() if key != name)
    error = error_of(lambda: check_source(source, condition))
    assert (error.kind, error.function, error.line) == ("missing", name, None)
    assert name in error.message


def test_missing_tiles_function():
    error = error_of(lambda: check_source("def abstract(state):\n    return 0\n", "QA", tile_coding=True))
    assert (error.kind, error.function) == ("missing", "tiles")


def test_a_name_that_is_not_a_function_is_missing():
    # Not a def: check_source does not see it; load_hooks does not accept it either.
    source = "similar = 3\n"
    assert error_of(lambda: check_source(source, "QS")).kind == "missing"


def test_q_needs_no_function():
    check_source("", "Q")
    check_source("x = 1\n", "Q")


@pytest.mark.parametrize(
    ("condition", "header"),
    [
        ("QR", "def shaping(state, action):"),  # too few
        ("QR", "def shaping(state):"),
        ("QS", "def similar(state):"),
        ("QA", "def abstract():"),
        ("QS", "def similar(state, action, extra):"),  # too many required
        ("QR", "def shaping(state, action, next_state, extra, more):"),
        ("QS", "def similar(state, action, *, key):"),  # required keyword-only
    ],
)
def test_wrong_signature(condition, header):
    name = header.split()[1].split("(")[0]
    source = f"import math\n\n{header}  # DEF\n    return 0\n"
    for call in (lambda: check_source(source, condition), lambda: load(source, condition)):
        error = error_of(call)
        assert (error.kind, error.function) == ("signature", name)
        assert error.line == line_of(source, "# DEF") == 3


@pytest.mark.parametrize(
    "header",
    [
        "def similar(state, action, extra=1):",
        "def similar(*args):",
        "def similar(state, *rest):",
        "def similar(s, a, *, key=None):",
        "def similar(state, action, /):",
    ],
)
def test_acceptable_signatures(header):
    check_source(f"{header}\n    return []\n", "QS")


def test_async_function_is_rejected():
    source = "\n\nasync def similar(state, action):\n    return []\n"
    error = error_of(lambda: check_source(source, "QS"))
    assert (error.kind, error.line) == ("signature", 3)


class Stuck(BaseException):
    """Raised by the alarm: not an Exception, so nothing may swallow it."""


def test_check_source_does_not_run_the_file():
    source = src("""
        while True:
            pass

        def similar(state, action):
            return []
    """)

    def alarm(signum, frame):
        raise Stuck

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, 5.0)
    try:
        started = time.perf_counter()
        check_source(source, "QS")
        assert time.perf_counter() - started < 1.0
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def test_check_source_has_no_side_effects(tmp_path):
    marker = tmp_path / "ran"
    source = f"open({str(marker)!r}, 'w').write('x')\n\ndef similar(state, action):\n    return []\n"
    check_source(source, "QS")
    assert not marker.exists()
    load(source, "QS")  # loading does run it
    assert marker.exists()


def test_error_while_loading_names_the_line():
    source = src("""
        import math

        TABLE = {1: 2}
        VALUE = TABLE[3]  # BAD

        def similar(state, action):
            return []
    """)
    error = error_of(lambda: load(source, "QS"))
    assert error.kind == "exception"
    assert error.line == line_of(source, "# BAD")
    assert "KeyError" in error.message


# --- exceptions inside the participant's functions -------------------------------------


def test_exception_names_the_raising_line():
    source = src("""
        def shaping(state, action, next_state):
            x = 1
            y = 0
            return x / y  # RAISE
    """)
    hooks = load(source, "QR")
    error = error_of(lambda: hooks.shaping(START, 0, START))
    assert (error.kind, error.function) == ("exception", "shaping")
    assert error.line == line_of(source, "# RAISE")
    assert "ZeroDivisionError" in error.message
    assert error.details and error.details[-1].startswith(f"line {error.line}, in shaping")


def test_exception_deep_inside_a_helper_names_the_helpers_line():
    source = src("""
        def far(state):
            return state[9]  # RAISE

        def near(state):
            return far(state) + 1  # CALL

        def similar(state, action):
            helper = near(state)  # TOP
            return []
    """)
    hooks = load(source, "QS")
    error = error_of(lambda: hooks.similar(START, 0))
    assert (error.kind, error.function) == ("exception", "similar")
    assert error.line == line_of(source, "# RAISE")
    assert "IndexError" in error.message
    # The participant's frames only, outermost first.
    lines = [int(d.split(",")[0].split()[1]) for d in error.details]
    assert lines == [line_of(source, m) for m in ("# TOP", "# CALL", "# RAISE")]
    assert error.as_dict()["line"] == error.line


def test_exception_inside_a_library_names_the_participants_line():
    source = src("""
        import math

        def shaping(state, action, next_state):
            return math.sqrt(-1.0)  # CALL
    """)
    hooks = load(source, "QR")
    error = error_of(lambda: hooks.shaping(START, 0, START))
    assert (error.kind, error.line) == ("exception", line_of(source, "# CALL"))


def test_exception_inside_a_generator():
    source = src("""
        def similar(state, action):
            yield (state, action, 0.5)
            raise ValueError("no more")  # RAISE
    """)
    hooks = load(source, "QS")
    error = error_of(lambda: hooks.similar(START, 0))
    assert (error.kind, error.line) == ("exception", line_of(source, "# RAISE"))


def test_recursion_is_reported():
    source = src("""
        def f(n):
            return f(n + 1)  # RAISE

        def abstract(state):
            return f(0)
    """)
    hooks = load(source, "QA")
    error = error_of(lambda: hooks.abstract(START))
    assert (error.kind, error.line) == ("exception", line_of(source, "# RAISE"))
    assert "RecursionError" in error.message


# --- values the functions return -------------------------------------------------------


SHAPING = src("""
    import math
    import numpy as np

    VALUE = None

    def shaping(state, action, next_state):
        return VALUE  # RETURN
""")


def shaping_returning(value):
    hooks = load(SHAPING, "QR")
    hooks.namespace["VALUE"] = value
    return hooks


@pytest.mark.parametrize("value", ["0.5", None, [0.5], (0.5,), True, 1j, {"a": 1}])
def test_shaping_wrong_return_type(value):
    hooks = shaping_returning(value)
    error = error_of(lambda: hooks.shaping(START, 0, START))
    assert (error.kind, error.function) == ("return_type", "shaping")
    assert error.line == line_of(SHAPING, "# RETURN")
    assert error.value == repr(value)


@pytest.mark.parametrize(
    "value", [float("nan"), float("inf"), -float("inf"), np.float64("nan"), np.float32("inf")]
)
def test_shaping_not_finite(value):
    hooks = shaping_returning(value)
    error = error_of(lambda: hooks.shaping(START, 0, START))
    assert (error.kind, error.function, error.line) == ("value", "shaping", line_of(SHAPING, "# RETURN"))


@pytest.mark.parametrize("value", [0, -3, 0.25, np.float32(0.5), np.int64(2), 1e300])
def test_shaping_accepts_real_numbers(value):
    hooks = shaping_returning(value)
    result = hooks.shaping(START, 0, START)
    assert isinstance(result, float) and result == float(value)


SIMILAR = src("""
    ITEMS = []

    def similar(state, action):
        return ITEMS  # RETURN
""")


def similar_returning(items, domain=SOCCER):
    hooks = load(SIMILAR, "QS", domain)
    hooks.namespace["ITEMS"] = items
    return hooks


@pytest.mark.parametrize("sigma", [1.5, -0.1, 1.0000001, float("nan"), float("inf"), "0.5", None, True])
def test_sigma_outside_0_1(sigma):
    hooks = similar_returning([(START, 0, sigma)])
    error = error_of(lambda: hooks.similar(START, 0))
    assert (error.kind, error.function, error.line) == ("value", "similar", line_of(SIMILAR, "# RETURN"))


@pytest.mark.parametrize(
    "state",
    [
        (8, 0, 0, 0, 0),
        (0, -1, 0, 0, 0),
        (0, 0, 0, 0, 2),
        (0, 0, 0, 0),
        (0, 0, 0, 0, 0, 0),
        (0.0, 0, 0, 0, 0),
        "state",
        5,
        None,
    ],
)
def test_similar_state_outside_the_domain(state):
    hooks = similar_returning([(START, 1, 0.5), (state, 0, 0.5)])
    error = error_of(lambda: hooks.similar(START, 0))
    assert (error.kind, error.function, error.line) == ("state", "similar", line_of(SIMILAR, "# RETURN"))


def test_similar_state_outside_pursuit():
    hooks = similar_returning([((20, 0, 0, 0), 0, 0.5)], PURSUIT)
    error = error_of(lambda: hooks.similar((1, 2, 3, 4), 0))
    assert error.kind == "state"
    hooks = similar_returning([((-19, 19, 0, 0), 0, 0.5)], PURSUIT)
    assert hooks.similar((1, 2, 3, 4), 0) == [((-19, 19, 0, 0), 0, 0.5)]


@pytest.mark.parametrize("action", [5, -1, 1.0, "UP", None, True])
def test_similar_action_outside_0_4(action):
    hooks = similar_returning([(START, action, 0.5)])
    error = error_of(lambda: hooks.similar(START, 0))
    assert (error.kind, error.function, error.line) == ("action", "similar", line_of(SIMILAR, "# RETURN"))


@pytest.mark.parametrize("item", ["abc", 5, None, (START, 0), (START, 0, 0.5, 1), {1, 2, 3}])
def test_similar_item_not_a_triple(item):
    hooks = similar_returning([item])
    error = error_of(lambda: hooks.similar(START, 0))
    assert (error.kind, error.function, error.line) == (
        "return_type",
        "similar",
        line_of(SIMILAR, "# RETURN"),
    )


@pytest.mark.parametrize("value", ["abc", 5, {"a": 1}, 0.5])
def test_similar_not_an_iterable_of_triples(value):
    hooks = similar_returning(value)
    error = error_of(lambda: hooks.similar(START, 0))
    assert (error.kind, error.function) == ("return_type", "similar")


def test_similar_accepts_good_answers():
    hooks = similar_returning(None)
    assert hooks.similar(START, 0) == []
    hooks = similar_returning([[list(START), np.int64(2), np.float32(0.5)], (START, 4, 0), (START, 0, 1)])
    assert hooks.similar(START, 0) == [(START, 2, 0.5), (START, 4, 0.0), (START, 0, 1.0)]
    hooks = similar_returning(iter([(START, 1, 0.25)]))
    assert hooks.similar(START, 0) == [(START, 1, 0.25)]


ABSTRACT = src("""
    VALUE = None

    def abstract(state):
        return VALUE  # RETURN
""")


@pytest.mark.parametrize("value", [[1, 2], {"a": 1}, {1, 2}, (1, [2])])
def test_abstract_unhashable(value):
    hooks = load(ABSTRACT, "QA")
    hooks.namespace["VALUE"] = value
    error = error_of(lambda: hooks.abstract(START))
    assert (error.kind, error.function, error.line) == (
        "return_type",
        "abstract",
        line_of(ABSTRACT, "# RETURN"),
    )


def test_abstract_accepts_hashables():
    hooks = load(ABSTRACT, "QA")
    for value in ((1, 2), 3, "x", None, frozenset({1})):
        hooks.namespace["VALUE"] = value
        assert hooks.abstract(START) == value


def test_calls_are_counted():
    hooks = similar_returning([])
    for _ in range(3):
        hooks.similar(START, 0)
    assert hooks.calls == 3


# --- errors from inside a training run -------------------------------------------------


def train(source, condition, domain=SOCCER, games=30):
    hooks = load(source, condition, domain)
    learner = SOCCER_LEARNER if domain is SOCCER else PURSUIT_LEARNER
    options = {} if domain is SOCCER else {"options": PursuitOptions()}
    spec = AgentSpec(condition, learner, **options)
    trainer = Trainer(domain, spec, hooks, np.random.default_rng(0))
    return error_of(lambda: trainer.play(games, learning=True))


def test_training_raises_an_exception_from_similar_with_its_line():
    source = src("""
        def helper(state, action):
            if state[4] == 1 and action == 3:
                return {}[state]  # RAISE
            return []

        def similar(state, action):
            return helper(state, action)
    """)
    error = train(source, "QS", games=200)
    assert (error.kind, error.function) == ("exception", "similar")
    assert error.line == line_of(source, "# RAISE")
    assert "KeyError" in error.message


def test_training_raises_nan_shaping():
    source = src("""
        def shaping(state, action, next_state):
            return float("nan") if next_state[4] == 0 else 0.0  # RETURN
    """)
    error = train(source, "QR")
    assert (error.kind, error.function, error.line) == ("value", "shaping", line_of(source, "# RETURN"))


def test_training_raises_string_shaping():
    source = src("""
        def shaping(state, action, next_state):
            return "1"  # RETURN
    """)
    error = train(source, "QR")
    assert (error.kind, error.line) == ("return_type", line_of(source, "# RETURN"))


def test_training_raises_bad_similar_state_and_action():
    source = src("""
        def similar(state, action):
            return [((9, 9, 9, 9, 9), action, 0.5)]  # RETURN
    """)
    error = train(source, "QS")
    assert (error.kind, error.line) == ("state", line_of(source, "# RETURN"))
    source = source.replace("((9, 9, 9, 9, 9), action, 0.5)", "(state, 7, 0.5)")
    error = train(source, "QS")
    assert (error.kind, error.line) == ("action", line_of(source, "# RETURN"))
    source = source.replace("(state, 7, 0.5)", "(state, action, 2.0)")
    assert train(source, "QS").kind == "value"


def test_training_raises_unhashable_abstract():
    source = src("""
        def abstract(state):
            return list(state)  # RETURN
    """)
    error = train(source, "QA")
    assert (error.kind, error.line) == ("return_type", line_of(source, "# RETURN"))


def test_training_raises_from_a_qrs_agent_in_pursuit():
    source = src("""
        def shaping(state, action, next_state):
            return 0.0

        def similar(state, action):
            dx, dy, px, py = state
            return [((dx, dy, px, py + 100), action, 0.5)]  # BAD
    """)
    error = train(source, "QRS", PURSUIT, games=2)
    assert (error.kind, error.function) == ("state", "similar")
    source = source.replace("return 0.0", "return 1 / 0  # RAISE").replace("py + 100", "py")
    error = train(source, "QRS", PURSUIT, games=2)
    assert (error.kind, error.function, error.line) == ("exception", "shaping", line_of(source, "# RAISE"))


def test_greedy_test_games_do_not_call_the_hooks():
    source = src("""
        def shaping(state, action, next_state):
            raise RuntimeError("called")

        def similar(state, action):
            raise RuntimeError("called")
    """)
    hooks = load(source, "QRS")
    trainer = Trainer(SOCCER, AgentSpec("QRS", SOCCER_LEARNER), hooks, np.random.default_rng(0))
    results = trainer.play(20, learning=False)
    assert results.shape == (20,) and hooks.calls == 0


# --- compiled hooks must fail where the Python function fails --------------------------

RARE_FAILURES = {
    # Integer division by zero on one state only (the start, learner holding the ball):
    # rare among random samples, met in about half of the games' first moves.
    "integer": """
        def shaping(state, action, next_state):
            d = 0 if state == (1, 4, 6, 3, 1) else 1
            return 0.5 * (10 // d)  # RAISE
    """,
    # A float division by zero whose inf is hidden by min().
    "float": """
        def shaping(state, action, next_state):
            d = 0.0 if state == (1, 4, 6, 3, 1) else 1.0
            return min(1.0, 1.0 / d)  # RAISE
    """,
}


@pytest.mark.parametrize("kind", sorted(RARE_FAILURES))
def test_training_reports_a_rare_division_by_zero(kind):
    # The Python function is the reference: it raises ZeroDivisionError on the start state,
    # so training must stop with that error at its line, compiled hooks or not.
    source = src(RARE_FAILURES[kind])
    hooks = load(source, "QR")
    with pytest.raises(HookError):
        hooks.shaping(START, 0, START)
    error = train(source, "QR", games=20)
    assert (error.kind, error.function) == ("exception", "shaping")
    assert error.line == line_of(source, "# RAISE")
    assert "ZeroDivisionError" in error.message


# --- the line of a bad value, and the size of similar's answer ---------------------------


def test_a_bad_value_names_the_return_that_gave_it():
    source = src("""
        def shaping(state, action, next_state):
            if next_state[4] == 1:
                return 0.5
            return float("inf")  # RETURN
    """)
    hooks = load(source, "QR")
    error = error_of(lambda: hooks.shaping(START, 0, (1, 4, 6, 3, 0)))
    assert (error.kind, error.line) == ("value", line_of(source, "# RETURN"))


def test_a_bad_sigma_names_the_return_among_several():
    source = src("""
        def similar(state, action):
            if action == 0:
                return []
            pairs = [(state, 0, 1.5)]
            return pairs  # RETURN
    """)
    hooks = load(source, "QS")
    error = error_of(lambda: hooks.similar(START, 1))
    assert (error.kind, error.line) == ("value", line_of(source, "# RETURN"))
    assert "1.5" in (error.value or "")


def test_a_bad_value_from_a_recursive_function_names_the_outermost_return():
    source = src("""
        def shaping(state, action, next_state, depth=0):
            if depth < 3:
                return [shaping(state, action, next_state, depth + 1)]  # RETURN
            return 0.0
    """)
    hooks = load(source, "QR")
    error = error_of(lambda: hooks.shaping(START, 0, START))
    assert (error.kind, error.line) == ("return_type", line_of(source, "# RETURN"))


def test_a_bad_item_from_a_generator_names_the_def():
    source = src("""
        def similar(state, action):  # DEF
            yield (state, 1, 0.5)
            yield (state, 2, 1.5)
    """)
    hooks = load(source, "QS")
    error = error_of(lambda: hooks.similar(START, 0))
    assert (error.kind, error.line) == ("value", line_of(source, "# DEF"))


def test_training_names_the_return_of_a_bad_sigma():
    source = src("""
        def similar(state, action):
            if state[4] == 0:
                return []
            return [(state, (action + 1) % 5, 1.5)]  # RETURN
    """)
    error = train(source, "QS")
    assert (error.kind, error.function, error.line) == ("value", "similar", line_of(source, "# RETURN"))


@pytest.mark.parametrize("lazy", [False, True])
def test_a_huge_similar_is_refused_at_its_return_without_copying_it(lazy):
    source = src("""
        import itertools

        LAZY = False

        def similar(state, action):
            if LAZY:
                return itertools.repeat((state, action, 0.5))  # LAZY
            return [(state, action, 0.5)] * 30_000_000  # LIST
    """)
    hooks = load(source, "QS")
    hooks.namespace["LAZY"] = lazy
    started = time.process_time()
    error = error_of(lambda: hooks.similar(START, 0))
    assert (error.kind, error.function) == ("limit", "similar")
    assert error.line == line_of(source, "# LAZY" if lazy else "# LIST")
    assert "65,536" in error.message
    assert time.process_time() - started < 20  # checking 30 M items took minutes


def test_the_most_items_similar_may_return_are_accepted():
    hooks = similar_returning([(START, 1, 0.5)] * 65_536)
    assert len(hooks.similar(START, 0)) == 65_536
    hooks = similar_returning([(START, 1, 0.5)] * 65_537)
    assert error_of(lambda: hooks.similar(START, 0)).kind == "limit"


def test_memory_running_out_in_the_engine_is_a_memory_limit():
    from app.rl.hooks import as_hook_error

    error = as_hook_error(MemoryError())
    assert error.kind == "memory_limit"

"""Participant functions compiled with numba, when they can be, behind the same callbacks.

A Pursuit participant test visits millions of distinct transitions; calling a Python
``shaping`` or ``similar`` for each costs microseconds, far more than the step itself. So
``compile_hooks`` tries to compile the participant's ``shaping`` and ``similar`` (and every
function of theirs or of the domain's helpers that these call) in nopython mode, wraps each
in a C callback with the same signature as the Python bridge's, and checks the compiled
answers against the Python ones on a sample of inputs. Anything it cannot compile, or any
disagreement, keeps the Python path: the Python function stays the reference.

A compiled function that raises cannot raise through native code: numba reports it as
"unraisable". ``FaultWatch`` catches that report and sets a flag the loop reads right after
the call; the loop stops and the Python function is called with the same arguments to tell
the participant what went wrong, at their line.
"""

from __future__ import annotations

import ast
import inspect
import math
import sys
import textwrap
import types
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numba as nb
import numpy as np
from numba import types as nbt

from app.rl.agents.callbacks import as_float64_pointer, as_int64_pointer
from app.rl.agents.jit import loop
from app.rl.agents.tables import FAULT, FAULT_FAILED, MAX_PAIRS, SCRATCH_KEY, SCRATCH_SIGMA
from app.rl.domains import pursuit, soccer
from app.rl.domains.registry import DomainSpec
from app.rl.hooks import Hooks, pair_keys
from app.rl.native_tiles import TileTable, key_type, tiles_wrapper

NATIVE_HOOKS = ("shaping", "similar", "tiles")
SAMPLE = 64
DOMAIN_MODULES = {soccer.__name__, pursuit.__name__}


class NativeCodec(NamedTuple):
    """A domain's state encoding and validity check, compiled."""

    decode: Any
    encode: Any
    valid: Any


@dataclass
class NativeHooks:
    """Addresses of compiled hooks, and why others stayed in Python."""

    addresses: dict[str, int] = field(default_factory=dict)
    reasons: dict[str, str] = field(default_factory=dict)
    keep: list[Any] = field(default_factory=list)
    calls: dict[str, Any] = field(default_factory=dict)  # each compiled hook, callable from Python
    tile_width: int = 0  # the compiled tiles' key width
    tile_block: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=np.int64))

    def tile_table(self) -> TileTable | None:
        """A fresh numbering of tile keys for one trainer, if ``tiles`` is compiled."""
        return TileTable(self.tile_width, self.tile_block) if "tiles" in self.addresses else None


def compile_hooks(hooks: Hooks, domain: DomainSpec) -> NativeHooks:
    """Compile what can be compiled; each hook either gets an address or a reason."""
    native = NativeHooks()
    for name in NATIVE_HOOKS:
        if not hooks.has(name):
            continue
        try:
            wrapper = build_wrapper(name, hooks, domain, native)
            check_against_python(name, wrapper, hooks, domain, native)
        except Exception as error:
            first_line = next(iter(str(error).splitlines()), "")
            native.reasons[name] = f"{type(error).__name__}: {first_line[:200]}"
            continue
        native.addresses[name] = wrapper.address
        native.calls[name] = wrapper.ctypes
        native.keep.append(wrapper)
    return native


def build_wrapper(name: str, hooks: Hooks, domain: DomainSpec, native: NativeHooks) -> Any:
    """The numba cfunc for hook ``name`` (compiles the participant's code)."""
    function = hooks.function(name)
    if name == "similar" and isinstance(function, types.FunctionType):
        function = with_typed_empty_lists(function, EMPTY_PAIRS[domain.id])
    jitted = jit_tree(function, hooks.filename, {})
    codec = NATIVE_CODECS[domain.id]
    if name == "shaping":
        return shaping_wrapper(jitted, codec.decode)
    if name == "tiles":
        native.tile_width, keyed = key_type(jitted, nb.typeof(domain.decode(0)))
        return tiles_wrapper(keyed, codec.decode, native.tile_width, native.tile_block)
    return similar_wrapper(jitted, codec.decode, codec.encode, codec.valid, domain.n_actions)


EMPTY_LIST_FACTORY = "__sasslab_empty_pairs__"


class EmptyListsToPairs(ast.NodeTransformer):
    """Rewrites each ``[]`` as a call that makes an empty list of pairs."""

    def visit_List(self, node: ast.List) -> ast.AST:
        """``[]`` becomes ``__sasslab_empty_pairs__()``; other lists stay."""
        self.generic_visit(node)
        if node.elts or not isinstance(node.ctx, ast.Load):
            return node
        call = ast.Call(func=ast.Name(EMPTY_LIST_FACTORY, ast.Load()), args=[], keywords=[])
        return ast.copy_location(call, node)


def with_typed_empty_lists(fn: types.FunctionType, factory: Any) -> types.FunctionType:
    """``fn`` recompiled from its source with every ``[]`` typed as a list of pairs.

    numba cannot type a bare ``[]`` (``return []`` in a branch, say); an empty list of
    (state, action, sigma) tuples is what ``similar`` means by it. The lines stay the same.
    """
    if fn.__closure__:
        return fn
    try:
        source = textwrap.dedent(inspect.getsource(fn))
    except (OSError, TypeError):
        return fn
    tree = ast.fix_missing_locations(EmptyListsToPairs().visit(ast.parse(source)))
    ast.increment_lineno(tree, fn.__code__.co_firstlineno - 1)
    namespace = dict(fn.__globals__)
    namespace[EMPTY_LIST_FACTORY] = factory
    exec(compile(tree, fn.__code__.co_filename, "exec"), namespace)
    rewritten: types.FunctionType = namespace[fn.__name__]
    return rewritten


def jit_tree(fn: Callable[..., Any], filename: str, done: dict[int, Any]) -> Any:
    """``fn`` compiled, with the plain functions it uses (theirs and the domain's) compiled too."""
    if id(fn) in done:
        return done[id(fn)]
    if id(fn) in TWINS:
        return TWINS[id(fn)]
    code = fn.__code__
    namespace = dict(fn.__globals__)
    for global_name in referenced_names(code):
        value = namespace.get(global_name)
        if isinstance(value, types.FunctionType) and compilable_source(value, filename):
            namespace[global_name] = jit_tree(value, filename, done)
        elif isinstance(value, list):
            # numba takes globals as constants and cannot freeze a list; a tuple reads the
            # same (a function that mutated a global would fail the check against Python).
            namespace[global_name] = tuple(value)
    clone = types.FunctionType(code, namespace, fn.__name__, fn.__defaults__, fn.__closure__)
    # Python semantics (division by zero raises), so a failure reaches FaultWatch.
    jitted = nb.njit(error_model="python", boundscheck=True)(clone)
    done[id(fn)] = jitted
    return jitted


def referenced_names(code: types.CodeType) -> set[str]:
    """Global names used by a code object and the code objects nested in it."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= referenced_names(const)
    return names


def compilable_source(fn: types.FunctionType, filename: str) -> bool:
    """Functions of the participant's file, or of the domain helper modules."""
    return fn.__code__.co_filename == filename or fn.__module__ in DOMAIN_MODULES


def shaping_wrapper(jitted: Any, decode: Any) -> Any:
    """double shaping(int64 s, int64 a, int64 s2): the value, NaN if it is not finite."""

    @nb.cfunc(nbt.float64(nbt.int64, nbt.int64, nbt.int64), error_model="numpy")
    def wrapper(s: int, a: int, s2: int) -> float:
        value = float(jitted(decode(s), a, decode(s2)))
        return value if math.isfinite(value) else math.nan

    return wrapper


def similar_wrapper(jitted: Any, decode: Any, encode: Any, valid: Any, n_actions: int) -> Any:
    """int64 similar(int64 s, int64 a): pairs into the scratch buffers; -1 if one is invalid."""
    key_address, sigma_address = SCRATCH_KEY.ctypes.data, SCRATCH_SIGMA.ctypes.data

    @nb.cfunc(nbt.int64(nbt.int64, nbt.int64), error_model="numpy")
    def wrapper(s: int, a: int) -> int:
        keys = nb.carray(as_int64_pointer(key_address), MAX_PAIRS)
        sigmas = nb.carray(as_float64_pointer(sigma_address), MAX_PAIRS)
        n = 0
        own = s * n_actions + a
        for state, action, sigma in jitted(decode(s), a):
            sigma = float(sigma)
            if not valid(state) or not 0 <= action < n_actions or not 0.0 <= sigma <= 1.0:
                return -1
            key = encode(state) * n_actions + action
            if sigma == 0.0 or key == own:
                continue
            n = add_pair(keys, sigmas, n, key, sigma)
            if n < 0:
                return -1
        return n

    return wrapper


@loop
def add_pair(keys: Any, sigmas: Any, n: int, key: int, sigma: float) -> int:
    """Add (key, sigma) keeping the largest sigma of a repeat; the new count, -1 if full."""
    for i in range(n):
        if keys[i] == key:
            sigmas[i] = max(sigmas[i], sigma)
            return n
    if n >= MAX_PAIRS:
        return -1
    keys[n] = key
    sigmas[n] = sigma
    return n + 1


def check_against_python(
    name: str, wrapper: Any, hooks: Hooks, domain: DomainSpec, native: NativeHooks
) -> None:
    """Raise unless the compiled hook answers like the Python one on a sample of inputs."""
    if name == "tiles":
        check_tiles(wrapper, hooks, domain, native)
        return
    rng = np.random.default_rng(12345)
    call = wrapper.ctypes
    for _ in range(SAMPLE):
        s, a, s2 = (
            int(rng.integers(domain.n_states)),
            int(rng.integers(domain.n_actions)),
            int(rng.integers(domain.n_states)),
        )
        with FaultWatch():
            native = call(s, a, s2) if name == "shaping" else call(s, a)
            faulted = bool(FAULT[FAULT_FAILED])
        if faulted:
            raise ValueError("the compiled function raised on a sample input")
        if name == "shaping":
            expected = hooks.shaping(domain.decode(s), a, domain.decode(s2))
            if not (native == expected or (math.isnan(native) and math.isnan(expected))):
                raise ValueError(f"compiled shaping gave {native}, Python {expected}")
        else:
            expected_pairs = python_pairs(hooks, domain, s, a)
            got = {int(SCRATCH_KEY[i]): float(SCRATCH_SIGMA[i]) for i in range(native)}
            if native < 0 or got != expected_pairs:
                raise ValueError("compiled similar disagrees with Python")
    hooks.calls = 0


def check_tiles(wrapper: Any, hooks: Hooks, domain: DomainSpec, native: NativeHooks) -> None:
    """Raise unless the compiled tiles number a sample of states' keys as the Python bridge does."""
    table = TileTable(native.tile_width, native.tile_block)  # alive while the wrapper writes to it
    table.activate()
    numbering: dict[Any, int] = {}
    rng = np.random.default_rng(12345)
    for _ in range(SAMPLE):
        s = int(rng.integers(domain.n_states))
        with FaultWatch():
            n = wrapper.ctypes(s)
            faulted = bool(FAULT[FAULT_FAILED])
        if faulted or n < 0:
            raise ValueError("the compiled function failed on a sample input")
        keys = hooks.tiles(domain.decode(s))
        expected = sorted({numbering.setdefault(key, len(numbering)) for key in keys})
        if [int(row) for row in SCRATCH_KEY[:n]] != expected:
            raise ValueError("compiled tiles disagree with Python")
    hooks.calls = 0


def python_pairs(hooks: Hooks, domain: DomainSpec, s: int, a: int) -> dict[int, float]:
    """What the Python path stores for similar(s, a)."""
    pairs = hooks.similar(domain.decode(s), a)
    return pair_keys(pairs, domain.encode, domain.n_actions, s * domain.n_actions + a)


class FaultWatch:
    """While active, an exception numba reports as unraisable sets FAULT's flag instead of printing."""

    def __enter__(self) -> FaultWatch:
        FAULT[FAULT_FAILED] = 0
        self.previous = sys.unraisablehook
        sys.unraisablehook = self._record
        return self

    def _record(self, unraisable: Any) -> None:
        FAULT[FAULT_FAILED] = 1

    def __exit__(self, *exc: object) -> None:
        sys.unraisablehook = self.previous


# Encodings and validity of each domain, compiled (the twins of the Python versions).
@loop
def soccer_decode(index: int) -> tuple[int, int, int, int, int]:
    """soccer.decode, compiled."""
    ball = index % 2
    index //= 2
    opp_y = index % 8
    index //= 8
    opp_x = index % 8
    index //= 8
    return (index // 8, index % 8, opp_x, opp_y, ball)


@loop
def soccer_encode(state: Any) -> int:
    """soccer.encode, compiled."""
    return (((state[0] * 8 + state[1]) * 8 + state[2]) * 8 + state[3]) * 2 + state[4]


@loop
def soccer_valid(state: Any) -> bool:
    """soccer.is_state for a tuple of five ints, compiled."""
    if len(state) != 5:
        return False
    return (
        0 <= state[0] < 8
        and 0 <= state[1] < 8
        and 0 <= state[2] < 8
        and 0 <= state[3] < 8
        and 0 <= state[4] <= 1
    )


@loop
def pursuit_decode(index: int) -> tuple[int, int, int, int]:
    """pursuit.decode, compiled."""
    d = index % 39
    index //= 39
    c = index % 39
    index //= 39
    return (index // 39 - 19, index % 39 - 19, c - 19, d - 19)


@loop
def pursuit_encode(state: Any) -> int:
    """pursuit.encode, compiled."""
    return (((state[0] + 19) * 39 + state[1] + 19) * 39 + state[2] + 19) * 39 + state[3] + 19


@loop
def pursuit_valid(state: Any) -> bool:
    """pursuit.is_state for a tuple of four ints, compiled."""
    if len(state) != 4:
        return False
    return -20 < state[0] < 20 and -20 < state[1] < 20 and -20 < state[2] < 20 and -20 < state[3] < 20


@loop
def empty_soccer_pairs() -> Any:
    """An empty list of soccer (state, action, sigma) pairs, typed."""
    pairs = [((0, 0, 0, 0, 0), 0, 0.0)]
    pairs.clear()
    return pairs


@loop
def empty_pursuit_pairs() -> Any:
    """An empty list of pursuit (state, action, sigma) pairs, typed."""
    pairs = [((0, 0, 0, 0), 0, 0.0)]
    pairs.clear()
    return pairs


EMPTY_PAIRS = {"soccer-v1": empty_soccer_pairs, "pursuit-v1": empty_pursuit_pairs}
NATIVE_CODECS = {
    "soccer-v1": NativeCodec(decode=soccer_decode, encode=soccer_encode, valid=soccer_valid),
    "pursuit-v1": NativeCodec(decode=pursuit_decode, encode=pursuit_encode, valid=pursuit_valid),
}
# Helpers whose Python form numba cannot compile (isinstance on arbitrary objects).
TWINS: dict[int, Any] = {id(soccer.is_state): soccer_valid, id(pursuit.is_state): pursuit_valid}

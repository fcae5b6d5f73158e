"""The participant's functions: their contracts, the checks on them, and ``HookError``.

A participant writes one small Python file. ``check_source`` reads it without running it
(syntax, the required functions, their parameters) in well under a second; ``load_hooks``
runs it and returns the functions wrapped so that every misuse becomes a ``HookError``
naming the function, the line in the participant's file and the offending value.

Contracts (states are tuples of ints, actions ints 0-4):
    QA   abstract(state) -> Hashable       the Q-table is keyed by the returned value
    QA   tiles(state) -> list[Hashable]    tile coding (Pursuit): Q is the sum over tiles
    QR   shaping(state, action, next_state) -> float, added to the reward
    QS   similar(state, action) -> iterable of (state2, action2, sigma), sigma in [0, 1]
    QRS  shaping and similar in one file
"""

from __future__ import annotations

import ast
import dis
import inspect
import itertools
import linecache
import math
import sys
import traceback
from collections.abc import Callable, Hashable, Iterable, Sized
from dataclasses import dataclass, field
from types import CodeType, FrameType, TracebackType
from typing import Any, NamedTuple

import numpy as np

from app.rl.agents.config import features_of

FILENAME = "agent.py"
PARAMETERS = {
    "abstract": ("state",),
    "tiles": ("state",),
    "shaping": ("state", "action", "next_state"),
    "similar": ("state", "action"),
}
MAX_VALUE_REPR = 120
MAX_SIMILAR_ITEMS = 65_536
"""The most items one call of similar may return, repeats and zero sigmas included: far more
than the engine keeps (1,024 distinct pairs), few enough to check in milliseconds. Checking
tens of millions of them took minutes and more memory than a run has."""
RETURN_OPCODES = frozenset({"RETURN_VALUE", "RETURN_CONST"})


@dataclass
class HookError(Exception):
    """A mistake in the participant's code, told in their terms."""

    kind: str
    """syntax, missing, signature, exception, return_type, value, state, action, limit
    (returned too much), memory_limit, forbidden (an operation the sandbox refuses)."""
    message: str
    function: str | None = None
    line: int | None = None
    value: str | None = None
    details: list[str] = field(default_factory=list)

    def __str__(self) -> str:
        where = f" (line {self.line})" if self.line else ""
        return f"{self.message}{where}"

    def as_dict(self) -> dict[str, Any]:
        """The error as plain data, as runs report it."""
        return {
            "kind": self.kind,
            "message": self.message,
            "line": self.line,
            "function": self.function,
            "value": self.value,
            "traceback": self.details,
        }


class DomainRules(NamedTuple):
    """What the checks need to know of a domain."""

    name: str
    n_actions: int
    is_state: Callable[[object], bool]
    state_doc: str


def short_repr(value: object) -> str:
    """A repr short enough for a message."""
    text = repr(value)
    return text if len(text) <= MAX_VALUE_REPR else text[: MAX_VALUE_REPR - 3] + "..."


def required_functions(condition: str, tile_coding: bool = False) -> tuple[str, ...]:
    """The functions a condition's file must define."""
    return features_of(condition).hooks(tile_coding)


def check_source(source: str, condition: str, tile_coding: bool = False, filename: str = FILENAME) -> None:
    """Static check without running anything: syntax, required functions and parameters."""
    tree = _parse(source, filename)
    defined = {
        node.name: node for node in tree.body if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
    }
    for name in required_functions(condition, tile_coding):
        node = defined.get(name)
        if node is None:
            raise _missing(name, condition)
        if isinstance(node, ast.AsyncFunctionDef):
            raise HookError("signature", f"{name} must be a plain function, not async", name, node.lineno)
        _check_arguments(name, node)


def _parse(source: str, filename: str) -> ast.Module:
    """The module's syntax tree, or a HookError at the offending line."""
    try:
        return ast.parse(source, filename=filename)
    except SyntaxError as error:
        raise HookError(
            "syntax", f"Syntax error: {error.msg}", None, error.lineno, short_repr((error.text or "").strip())
        ) from None


def _missing(name: str, condition: str) -> HookError:
    """The error for a required function that is not there."""
    params = ", ".join(PARAMETERS[name])
    return HookError("missing", f"The {condition} condition needs a function {name}({params})", name)


def _check_arguments(name: str, node: ast.FunctionDef) -> None:
    """The function takes exactly the contract's positional parameters."""
    args = node.args
    positional = [*args.posonlyargs, *args.args]
    needed = len(PARAMETERS[name])
    required = len(positional) - len(args.defaults)
    kw_required = [a for a, d in zip(args.kwonlyargs, args.kw_defaults, strict=True) if d is None]
    if (args.vararg is None and len(positional) < needed) or required > needed or kw_required:
        expected = ", ".join(PARAMETERS[name])
        raise HookError("signature", f"{name} must take ({expected})", name, node.lineno)


class Hooks:
    """The participant's functions, wrapped with the contract's checks."""

    def __init__(self, namespace: dict[str, Any], rules: DomainRules, filename: str) -> None:
        self.namespace = namespace
        self.rules = rules
        self.filename = filename
        self.calls = 0
        self.last_args: tuple[Any, ...] = ()
        """The arguments of the latest call: a bad value's ``return`` is found by calling again."""
        self.memo: dict[str, Any] = {}
        """What the engine derives from these functions once (their compiled forms)."""

    def function(self, name: str) -> Callable[..., Any]:
        """The participant's function ``name``."""
        return self.namespace[name]

    def has(self, name: str) -> bool:
        """Whether the file defines ``name``."""
        return callable(self.namespace.get(name))

    def _call(self, name: str, *args: Any) -> Any:
        """Call a participant function; its exceptions become HookErrors at their line."""
        self.calls += 1
        self.last_args = args
        try:
            return self.namespace[name](*args)
        except HookError:
            raise
        except RecursionError as error:
            raise self._from_exception(name, error, "exception") from None
        except Exception as error:
            raise self._from_exception(name, error, error_kind(error)) from None

    def _from_exception(self, name: str, error: BaseException, kind: str) -> HookError:
        """A HookError at the participant's deepest frame, with their frames only."""
        frames = participant_frames(error.__traceback__, self.filename)
        line = frames[-1].lineno if frames else self._def_line(name)
        details = [f"line {f.lineno}, in {f.name}: {(f.line or '').strip()}" for f in frames]
        message = f"{type(error).__name__} in {name}: {error}"
        return HookError(kind, message, name, line, short_repr(error), details)

    def _def_line(self, name: str) -> int | None:
        """The line of the function's ``def``."""
        code: CodeType | None = getattr(self.namespace.get(name), "__code__", None)
        return code.co_firstlineno if code else None

    def return_line(self, name: str) -> int | None:
        """The line of the ``return`` that gave the latest call's value; else the ``def``'s."""
        function = self.namespace.get(name)
        code: CodeType | None = getattr(function, "__code__", None)
        if function is None or code is None:
            return None
        if code.co_flags & (inspect.CO_GENERATOR | inspect.CO_ASYNC_GENERATOR):
            return code.co_firstlineno  # items come from yields, not from a return
        lines = return_lines(code)
        if len(lines) == 1:
            return lines.pop()
        return traced_return_line(function, code, self.last_args) or code.co_firstlineno

    def _bad(self, kind: str, name: str, message: str, value: object) -> HookError:
        """A HookError about a value the function returned, at that ``return``."""
        return HookError(kind, message, name, self.return_line(name), short_repr(value))

    def abstract(self, state: tuple[int, ...]) -> Hashable:
        """The abstract state; it must be hashable."""
        value = self._call("abstract", state)
        try:
            hash(value)
        except TypeError:
            raise self._bad(
                "return_type",
                "abstract",
                f"abstract must return a hashable value (a tuple, int or str), got {type(value).__name__}",
                value,
            ) from None
        return value

    def tiles(self, state: tuple[int, ...]) -> list[Hashable]:
        """The active tiles; a non-empty list of hashable keys."""
        value = self._call("tiles", state)
        if isinstance(value, str | bytes) or not isinstance(value, Iterable):
            raise self._bad("return_type", "tiles", "tiles must return a list of tile keys", value)
        keys = list(value)
        if not keys:
            raise self._bad("value", "tiles", "tiles must return at least one tile", value)
        for key in keys:
            try:
                hash(key)
            except TypeError:
                raise self._bad("return_type", "tiles", "each tile key must be hashable", key) from None
        return keys

    def shaping(self, state: tuple[int, ...], action: int, next_state: tuple[int, ...]) -> float:
        """The shaping reward; a finite real number."""
        value = self._call("shaping", state, action, next_state)
        if type(value) is float and math.isfinite(value):  # the common case, checked fast
            return value
        if isinstance(value, bool) or not _is_real(value):
            raise self._bad(
                "return_type", "shaping", f"shaping must return a number, got {type(value).__name__}", value
            )
        number = float(value)
        if not math.isfinite(number):
            raise self._bad("value", "shaping", f"shaping returned {number}, not a finite number", value)
        return number

    def similar(self, state: tuple[int, ...], action: int) -> list[tuple[tuple[int, ...], int, float]]:
        """The similar pairs, each checked: a domain state, an action, sigma in [0, 1]."""
        value = self._call("similar", state, action)
        if value is None:
            return []
        if isinstance(value, str | bytes | dict) or not isinstance(value, Iterable):
            raise self._bad(
                "return_type", "similar", "similar must return a list of (state, action, sigma) tuples", value
            )
        return [self._checked_pair(item) for item in self._items(value)]

    def _items(self, value: Iterable[Any]) -> list[Any]:
        """similar's items, refused beyond MAX_SIMILAR_ITEMS before any copy is made of them."""
        if isinstance(value, Sized) and len(value) > MAX_SIMILAR_ITEMS:
            raise self._too_many_pairs(f"{len(value):,}")
        items = _iterate(self, itertools.islice(value, MAX_SIMILAR_ITEMS + 1))
        if len(items) > MAX_SIMILAR_ITEMS:
            raise self._too_many_pairs(f"more than {MAX_SIMILAR_ITEMS:,}")
        return items

    def _too_many_pairs(self, count: str) -> HookError:
        message = f"similar returned {count} pairs; at most {MAX_SIMILAR_ITEMS:,}"
        return HookError("limit", message, "similar", self.return_line("similar"))

    def _checked_pair(self, item: object) -> tuple[tuple[int, ...], int, float]:
        """One (state, action, sigma) triple, validated."""
        if not isinstance(item, tuple | list) or len(item) != 3:
            raise self._bad(
                "return_type", "similar", "each item of similar must be a (state, action, sigma) tuple", item
            )
        state, action, sigma = item
        state = tuple(state) if isinstance(state, list) else state
        if not self.rules.is_state(state):
            raise self._bad(
                "state",
                "similar",
                f"similar returned a state outside {self.rules.name}: expected {self.rules.state_doc}",
                state,
            )
        if isinstance(action, bool) or not _is_int(action) or not 0 <= action < self.rules.n_actions:
            raise self._bad(
                "action",
                "similar",
                f"similar returned an action outside 0-{self.rules.n_actions - 1}",
                action,
            )
        if isinstance(sigma, bool) or not _is_real(sigma) or not 0.0 <= float(sigma) <= 1.0:
            raise self._bad("value", "similar", "similar returned a sigma outside [0, 1]", sigma)
        return tuple(int(v) for v in state), int(action), float(sigma)


def pair_keys(
    pairs: list[tuple[tuple[int, ...], int, float]],
    encode: Callable[[tuple[int, ...]], int],
    n_actions: int,
    own: int,
) -> dict[int, float]:
    """Checked pairs as {state * n_actions + action: sigma}, in first-seen order.

    The pair itself (``own``) is the platform's (sigma 1) and is dropped; repeats keep
    their largest sigma; sigma 0 changes nothing and is dropped.
    """
    keys: dict[int, float] = {}
    for state, action, sigma in pairs:
        key = encode(state) * n_actions + action
        if sigma > 0.0 and key != own and sigma > keys.get(key, 0.0):
            keys[key] = sigma
    return keys


def return_lines(code: CodeType) -> set[int]:
    """The lines of the function's returns (an implicit ``return None`` included)."""
    return {
        instruction.positions.lineno
        for instruction in dis.get_instructions(code)
        if instruction.opname in RETURN_OPCODES
        and instruction.positions is not None
        and instruction.positions.lineno is not None
    }


def traced_return_line(function: Callable[..., Any], code: CodeType, args: tuple[Any, ...]) -> int | None:
    """The line the function returns from when called with ``args`` again (it is pure).

    Only on the way to an error: a profiler on every call would cost more than the call.
    """
    lines: list[int] = []

    def profile(frame: FrameType, event: str, arg: object) -> None:
        if event == "return" and frame.f_code is code:
            lines.append(frame.f_lineno)  # the outermost call returns last

    previous = sys.getprofile()
    sys.setprofile(profile)
    try:
        function(*args)
    except Exception:
        return None
    finally:
        sys.setprofile(previous)
    return lines[-1] if lines else None


def _iterate(hooks: Hooks, value: Iterable[Any]) -> list[Any]:
    """Materialise the participant's iterable, reporting failures inside a generator."""
    try:
        return list(value)
    except Exception as error:
        raise hooks._from_exception("similar", error, "exception") from None


def _is_real(value: object) -> bool:
    """Whether ``value`` is a real number (Python or numpy)."""
    return type(value) is float or isinstance(value, int | float | np.integer | np.floating)


def _is_int(value: object) -> bool:
    """Whether ``value`` is an integer (Python or numpy)."""
    return isinstance(value, int | np.integer)


def error_kind(error: BaseException) -> str:
    """The kind of HookError an exception in the participant's code is.

    An exception class may name its own kind (``hook_error_kind``): the sandbox's refusals
    are "forbidden" whatever the participant's code does with them.
    """
    if isinstance(error, MemoryError):
        return "memory_limit"
    kind = getattr(type(error), "hook_error_kind", "exception")
    return kind if isinstance(kind, str) else "exception"


def participant_frames(tb: TracebackType | None, filename: str) -> list[traceback.FrameSummary]:
    """The traceback's frames that are in the participant's file."""
    return [frame for frame in traceback.extract_tb(tb) if frame.filename == filename]


def load_hooks(
    source: str,
    condition: str,
    rules: DomainRules,
    tile_coding: bool = False,
    filename: str = FILENAME,
) -> Hooks:
    """Run the participant's file and return its functions, checked against the contract."""
    check_source(source, condition, tile_coding, filename)
    code = compile(source, filename, "exec")
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    namespace: dict[str, Any] = {"__name__": "participant", "__file__": filename}
    try:
        exec(code, namespace)
    except Exception as error:
        frames = participant_frames(error.__traceback__, filename)
        line = frames[-1].lineno if frames else None
        raise HookError(
            error_kind(error),
            f"{type(error).__name__} while loading the file: {error}",
            None,
            line,
            short_repr(error),
        ) from None
    for name in required_functions(condition, tile_coding):
        if not callable(namespace.get(name)):
            raise _missing(name, condition)
    return Hooks(namespace, rules, filename)


def as_hook_error(error: BaseException) -> HookError:
    """Any failure inside a callback as a HookError; a platform fault says so."""
    if isinstance(error, HookError):
        return error
    if isinstance(error, MemoryError):  # the run's memory limit, reached by the engine's own work
        return HookError("memory_limit", "the run needed more memory than it may have")
    return HookError("internal", f"internal error: {type(error).__name__}: {error}")

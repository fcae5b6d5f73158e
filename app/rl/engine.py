"""Runs games on the compiled path: allocates the tables, bridges to the participant's hooks.

The compiled loop calls back into Python only when a hook's answer is not cached yet; the
bridge calls the participant's function once per distinct input, validates the answer and
writes it where the loop reads it. A failure is kept here and raised once the loop returns.
"""

from __future__ import annotations

import ctypes
from collections.abc import Hashable
from typing import Any

import numpy as np

from app.rl.agents.config import AgentSpec, LearnerConfig
from app.rl.agents.kernels import (
    CALLBACK_SLOTS,
    CB_SHAPING,
    CB_SIMILAR,
    CB_TILES,
    CONFIG_SLOTS,
    FAILED,
    GROW,
    OK,
    PARAMETER_SLOTS,
    S_STEPS,
    STAT_SLOTS,
)
from app.rl.agents.tables import (
    ABSTRACT,
    FAULT,
    FAULT_ACTION,
    FAULT_CALLBACK,
    FAULT_FAILED,
    FAULT_NEXT_STATE,
    FAULT_STATE,
    MAX_PAIRS,
    MAX_TILES,
    RAW,
    TILE_CAPACITY,
    TILES,
    WEIGHT_UPDATES,
    HookCache,
    grown,
    new_cache,
    new_learner,
)
from app.rl.domains.registry import DomainSpec
from app.rl.hooks import HookError, Hooks, as_hook_error
from app.rl.memo import Memo, memo_of
from app.rl.native import FaultWatch, NativeHooks, compile_hooks, python_pairs

ABSTRACT_CB = ctypes.CFUNCTYPE(ctypes.c_int64, ctypes.c_int64)
TILES_CB = ctypes.CFUNCTYPE(ctypes.c_int64, ctypes.c_int64)
SHAPING_CB = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64)
SIMILAR_CB = ctypes.CFUNCTYPE(ctypes.c_int64, ctypes.c_int64, ctypes.c_int64)


def address_of(callback: Any) -> int:
    """The C function pointer of a ctypes callback, as the compiled loop calls it."""
    pointer = ctypes.cast(callback, ctypes.c_void_p).value
    if pointer is None:
        raise RuntimeError("a callback without an address")
    return pointer


class Bridge:
    """The callbacks the compiled loop makes on a cache miss."""

    def __init__(
        self, hooks: Hooks | None, domain: DomainSpec, cache: HookCache, native: NativeHooks | None = None
    ) -> None:
        self.hooks = hooks
        self.native = native  # holds the compiled callbacks while their addresses are in use
        self.domain = domain
        self.scratch_key = cache.scratch_key
        self.scratch_sigma = cache.scratch_sigma
        self.error: HookError | None = None
        self.abstract_ids: dict[Hashable, int] = {}
        self.tile_ids: dict[Hashable, int] = {}
        self.tile_table = native.tile_table() if native else None  # the compiled tiles' numbering
        self.callbacks = {
            "abstract": ABSTRACT_CB(self._guard(self.abstract, -1)),
            "tiles": TILES_CB(self._guard(self.tiles, -1)),
            "shaping": SHAPING_CB(self._guard(self.shaping, float("nan"))),
            "similar": SIMILAR_CB(self._guard(self.similar, -1)),
        }
        # The compiled loop holds only the addresses; self.callbacks keeps them alive.
        # A hook compiled from the participant's code replaces its Python callback.
        addresses = {name: address_of(callback) for name, callback in self.callbacks.items()}
        if native:
            addresses.update(native.addresses)
        self.addresses = CALLBACK_SLOTS.pack(**addresses)

    def explain_fault(self, fault: np.ndarray) -> HookError:
        """The error behind a failed callback: kept from Python, or reproduced in Python."""
        if self.error is not None:
            return self.error
        which = int(fault[FAULT_CALLBACK])
        s, a, s2 = int(fault[FAULT_STATE]), int(fault[FAULT_ACTION]), int(fault[FAULT_NEXT_STATE])
        return self._reproduce(which, s, a, s2)

    def _reproduce(self, which: int, s: int, a: int, s2: int) -> HookError:
        """The participant's error, from calling the Python form of a failed compiled callback."""
        try:
            if which == CB_TILES and self.tile_table is not None and self.tile_table.full:
                raise self._too_many_tiles()
            if which == CB_SHAPING:
                self.shaping(s, a, s2)
            elif which == CB_SIMILAR:
                self.similar(s, a)
            elif which == CB_TILES:
                self.tiles(s)
        except HookError as error:
            return error
        return HookError(
            "internal",
            "internal error: a compiled participant function failed "
            "where its Python form did not; the researcher has been notified",
        )

    def _guard(self, method: Any, failed: Any) -> Any:
        """Wrap a callback: any exception is kept and answered with ``failed``."""

        def callback(*args: int) -> Any:
            try:
                return method(*args)
            except BaseException as error:
                self.error = as_hook_error(error)
                return failed

        return callback

    def _hooks(self) -> Hooks:
        """The participant's hooks (a callback without them is a platform fault)."""
        if self.hooks is None:
            raise HookError("internal", "internal error: a hook was called for an agent without one")
        return self.hooks

    def abstract(self, s: int) -> int:
        """Row of the abstract state of state index ``s``."""
        key = self._hooks().abstract(self.domain.decode(s))
        return self.abstract_ids.setdefault(key, len(self.abstract_ids))

    def tiles(self, s: int) -> int:
        """Write the tile rows of state index ``s`` into the scratch buffer; their count."""
        keys = self._hooks().tiles(self.domain.decode(s))
        if len(keys) > MAX_TILES:
            raise HookError(
                "limit",
                f"tiles returned {len(keys)} tiles; at most {MAX_TILES}",
                "tiles",
                self._hooks()._def_line("tiles"),
            )
        rows = {self.tile_ids.setdefault(key, len(self.tile_ids)) for key in keys}
        if len(self.tile_ids) > TILE_CAPACITY:
            raise self._too_many_tiles()
        for i, row in enumerate(sorted(rows)):
            self.scratch_key[i] = row
        return len(rows)

    def tile_rows(self, s: int) -> list[int]:
        """The weight rows of state index ``s``, numbered as the compiled loop numbers them."""
        count = self.tiles(s) if self.tile_table is None else self._compiled_tiles(s)
        return [int(row) for row in self.scratch_key[:count]]

    def _compiled_tiles(self, s: int) -> int:
        """The compiled tiles' count for ``s`` (rows in the scratch buffer), called from Python."""
        assert self.native is not None and self.tile_table is not None
        self.tile_table.activate()
        with FaultWatch():
            count = int(self.native.calls["tiles"](s))
            failed = bool(FAULT[FAULT_FAILED])
        if failed or count < 0:
            raise self._reproduce(CB_TILES, s, 0, 0)
        return count

    def _too_many_tiles(self) -> HookError:
        """The error of a tiles function that used more tiles than a run may have."""
        line = self._hooks()._def_line("tiles")
        return HookError("limit", f"tiles used more than {TILE_CAPACITY} distinct tiles", "tiles", line)

    def activate(self) -> None:
        """Point the compiled callbacks at this bridge's own state, before the loop runs."""
        if self.tile_table is not None:
            self.tile_table.activate()

    def shaping(self, s: int, a: int, s2: int) -> float:
        """The shaping reward of a transition given by state indices."""
        decode = self.domain.decode
        return self._hooks().shaping(decode(s), a, decode(s2))

    def similar(self, s: int, a: int) -> int:
        """Write the similar pairs of (s, a) into the scratch buffers; their count."""
        best = python_pairs(self._hooks(), self.domain, s, a)
        if len(best) > MAX_PAIRS:
            raise HookError(
                "limit",
                f"similar returned {len(best)} pairs; at most {MAX_PAIRS}",
                "similar",
                self._hooks()._def_line("similar"),
            )
        for i, (key, sigma) in enumerate(best.items()):
            self.scratch_key[i] = key
            self.scratch_sigma[i] = sigma
        return len(best)


def feature_mode(spec: AgentSpec) -> int:
    """How states map to weight rows for this agent."""
    if spec.features.abstracts:
        return TILES if spec.tile_coding else ABSTRACT
    return RAW


def learner_parameters(learner: LearnerConfig) -> np.ndarray:
    """The learner's parameters as the compiled loop reads them."""
    return PARAMETER_SLOTS.pack(
        alpha=learner.alpha,
        gamma=learner.gamma,
        epsilon=learner.epsilon,
        lam=learner.lam,
        trace_cutoff=learner.trace_cutoff,
    )


def native_hooks(hooks: Hooks, domain: DomainSpec) -> NativeHooks:
    """The hooks' compiled forms, made once per loaded file and domain."""
    key = f"native:{domain.id}"
    if key not in hooks.memo:
        hooks.memo[key] = compile_hooks(hooks, domain)
    native: NativeHooks = hooks.memo[key]
    return native


SMALL_PAIR_SPACE = 1 << 20
"""Below this many (state, action) pairs the participant's functions stay in Python: each
distinct input is asked once and cached, and the whole cache stays in the CPU's caches
(Soccer: 40,960 pairs, a test asks about 1,000-3,000 of them, some 0.05 s), while compiling
them costs 0.3-1 s of the participant's wait. Above it (Pursuit: 11.6 M) millions of inputs
are asked, and the compiled functions are called every time instead of cached: a lookup
would miss the CPU's caches, and the call is cheaper."""


def worth_compiling(domain: DomainSpec) -> bool:
    """Whether the domain's hooks are asked often enough to be worth compiling."""
    return domain.n_states * domain.n_actions > SMALL_PAIR_SPACE


class Trainer:
    """One agent (one learner per predator) learning and playing on the compiled path."""

    def __init__(
        self,
        domain: DomainSpec,
        spec: AgentSpec,
        hooks: Hooks | None,
        rng: np.random.Generator,
        compiled_hooks: bool = True,
        memoise: bool = False,
        cache: HookCache | None = None,
    ) -> None:
        """``memoise`` keeps every hook answer in the cache (see ``app.rl.memo``); ``cache``
        starts from answers given (a trusted replay, with no hooks)."""
        self.domain = domain
        self.spec = spec
        self.rng = rng
        mode = feature_mode(spec)
        features = spec.features
        compile_them = hooks is not None and compiled_hooks and worth_compiling(domain)
        native = native_hooks(hooks, domain) if hooks and compile_them else None
        compiled = native.addresses if native else {}
        # Compiled hooks are called every time instead of cached (similar only in RAW mode,
        # where no other callback can clobber the scratch buffers before the answer is used).
        # ``memoise`` keeps every answer, so that the cache is the whole record of the hooks.
        direct_shaping = "shaping" in compiled and not memoise
        direct_similar = "similar" in compiled and not memoise and mode == RAW
        self.cache = cache or new_cache(
            domain.n_states,
            mode,
            shaping=features.uses_shaping and not direct_shaping,
            similar=features.uses_similar and not direct_similar,
        )
        rows = TILE_CAPACITY if mode == TILES else domain.n_states
        self.learners = [new_learner(rows, domain.n_actions, spec.learner) for _ in range(domain.learners)]
        self.bridge = Bridge(hooks, domain, self.cache, native)
        self.cfg = CONFIG_SLOTS.pack(
            mode=mode,
            uses_shaping=features.uses_shaping,
            uses_similar=features.uses_similar,
            ties_random=spec.learner.ties_random,
            actions=domain.n_actions,
            states=domain.n_states,
            direct_shaping=direct_shaping,
            direct_similar=direct_similar,
        )
        self.par = learner_parameters(spec.learner)
        self.opts = domain.options_array(spec.options)
        self.ep = domain.episode_slots.zeros()
        self.in_game = domain.episode_slots.index("in_game")
        self.stats = STAT_SLOTS.zeros()
        self.scratch_vals = np.zeros(domain.n_actions, dtype=np.float64)
        self.scratch_rows = np.zeros(MAX_TILES, dtype=np.int64)

    @property
    def env_steps(self) -> int:
        """Environment iterations so far."""
        return int(self.stats[S_STEPS])

    @property
    def q_updates(self) -> int:
        """Weight updates so far."""
        return sum(int(learner.counters[WEIGHT_UPDATES]) for learner in self.learners)

    @property
    def hook_calls(self) -> int:
        """Calls of the participant's functions so far."""
        return self.bridge.hooks.calls if self.bridge.hooks else 0

    def memo(self, repetition: int) -> Memo:
        """The hook cache's answers (every one, with ``memoise``), compacted."""
        return memo_of(self.cache, repetition)

    def play(self, n_games: int, learning: bool) -> np.ndarray:
        """Play ``n_games`` whole games; each game's outcome (the domain's raw result)."""
        results = np.zeros(n_games, dtype=np.int64)
        done = 0
        self.ep[self.in_game] = 0  # a batch starts a fresh game
        self.bridge.activate()
        while done < n_games:
            with FaultWatch():
                status, ended = self._kernel(n_games - done, learning, results[done:])
            done += ended
            if status == GROW:
                self.cache = grown(self.cache, self.domain.learners)
            elif status == FAILED:
                raise self.bridge.explain_fault(self.cache.fault)
            elif status != OK:
                raise RuntimeError(f"unexpected kernel status {status}")
        return results

    def _kernel(self, n_games: int, learning: bool, results: np.ndarray) -> tuple[int, int]:
        """One call of the domain's compiled loop."""
        args = (
            self.cache,
            self.cfg,
            self.par,
            self.opts,
            self.bridge.addresses,
            self.rng,
            results,
            self.stats,
            self.scratch_vals,
            self.scratch_rows,
        )
        status, ended = self.domain.play(n_games, learning, self.ep, *self.learners, *args)
        return int(status), int(ended)

"""Mario's record of its hooks' answers, keyed by states, and the trusted replay's stand-ins.

The engine's memo (``app.rl.memo``) holds the hook cache, keyed by state number. Mario's
cache is keyed by rows, which are numbered in the order a run meets states, so it cannot be
read by a process that numbers them again. Its functions are called from Python, so the
record is taken there instead: ``RecordingHooks`` keeps every answer by state key (packed
into a ``Memo``'s arrays, as the docstring of ``memo_of_answers`` says), and ``MemoHooks``,
built from a memo with every value checked, answers the trusted replay's calls from it; a
call it has no answer for stops the replay. Row numbers in the replay may differ from the
run's, but a state's weights do not depend on its row, so the scores are the run's.
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from typing import Any

import numpy as np

from app.rl.domains.mario.game import N_ACTIONS
from app.rl.domains.mario.observe import N_STATES, State, decode, encode
from app.rl.hooks import MAX_SIMILAR_ITEMS, HookError, Hooks
from app.rl.memo import Memo, MemoError

Pair = tuple[int, int, float]


class RecordingHooks:
    """The participant's functions, every answer kept by state key."""

    def __init__(self, hooks: Hooks) -> None:
        self.hooks = hooks
        self.abstract_ids: dict[Hashable, int] = {}
        self.abstracts: dict[int, int] = {}
        self.shapes: dict[tuple[int, int, int], float] = {}
        self.similars: dict[tuple[int, int], list[Pair]] = {}

    @property
    def calls(self) -> int:
        return self.hooks.calls

    def _def_line(self, name: str) -> int | None:
        return self.hooks._def_line(name)

    def abstract(self, state: tuple[int, ...]) -> Hashable:
        value = self.hooks.abstract(state)
        self.abstracts[key_of(state)] = self.abstract_ids.setdefault(value, len(self.abstract_ids))
        return value

    def shaping(self, state: tuple[int, ...], action: int, next_state: tuple[int, ...]) -> float:
        value = self.hooks.shaping(state, action, next_state)
        self.shapes[(key_of(state), action, key_of(next_state))] = value
        return value

    def similar(self, state: tuple[int, ...], action: int) -> list[tuple[tuple[int, ...], int, float]]:
        pairs = self.hooks.similar(state, action)
        self.similars[(key_of(state), action)] = [(key_of(s2), a2, float(sigma)) for s2, a2, sigma in pairs]
        return pairs

    def memo(self, repetition: int) -> Memo:
        """The answers so far as a memo (see ``memo_of_answers``)."""
        return memo_of_answers(repetition, self.abstracts, self.shapes, self.similars)


def key_of(state: tuple[int, ...]) -> int:
    return encode(state)  # type: ignore[arg-type]


def memo_of_answers(
    repetition: int,
    abstracts: dict[int, int],
    shapes: dict[tuple[int, int, int], float],
    similars: dict[tuple[int, int], list[Pair]],
) -> Memo:
    """Mario's answers in a memo's arrays, keyed by state key (not by row).

    ``row_states`` and ``row_values``: a state's key and its abstract state's number (in order
    of first answer); ``shape_keys`` key * 12 + action, ``shape_next`` the next state's key,
    ``shape_values`` the value; ``sim_keys`` key * 12 + action with ``sim_offsets`` and
    ``sim_counts`` into ``pair_keys`` (key * 12 + action) and ``pair_sigmas``, as returned.
    """
    none = np.zeros(0, dtype=np.int64)
    offsets: list[int] = []
    pair_keys: list[int] = []
    sigmas: list[float] = []
    for answer in similars.values():
        offsets.append(len(pair_keys))
        pair_keys += [key * N_ACTIONS + action for key, action, _ in answer]
        sigmas += [sigma for _, _, sigma in answer]
    return Memo(
        repetition=repetition,
        row_states=np.array(list(abstracts), dtype=np.int64),
        row_values=np.array(list(abstracts.values()), dtype=np.int64),
        tile_states=none,
        tile_offsets=none,
        tile_pool=none,
        shape_keys=np.array([s * N_ACTIONS + a for s, a, _ in shapes], dtype=np.int64),
        shape_values=np.array(list(shapes.values()), dtype=np.float64),
        sim_keys=np.array([s * N_ACTIONS + a for s, a in similars], dtype=np.int64),
        sim_offsets=np.array(offsets, dtype=np.int64),
        sim_counts=np.array([len(answer) for answer in similars.values()], dtype=np.int64),
        pair_keys=np.array(pair_keys, dtype=np.int64),
        pair_sigmas=np.array(sigmas, dtype=np.float64),
        shape_next=np.array([s2 for _, _, s2 in shapes], dtype=np.int64),
    )


class MemoHooks:
    """A repetition's recorded answers in the place of the participant's functions."""

    calls = 0

    def __init__(self, memo: Memo) -> None:
        check_answers(memo)
        self.abstracts = dict(zip(memo.row_states.tolist(), memo.row_values.tolist(), strict=True))
        shape_pairs = zip(memo.shape_keys.tolist(), memo.shape_next.tolist(), strict=True)
        self.shapes = {
            (k // N_ACTIONS, k % N_ACTIONS, s2): v
            for (k, s2), v in zip(shape_pairs, memo.shape_values.tolist(), strict=True)
        }
        self.similars: dict[tuple[int, int], list[tuple[State, int, float]]] = {}
        for key, offset, count in zip(
            memo.sim_keys.tolist(), memo.sim_offsets.tolist(), memo.sim_counts.tolist(), strict=True
        ):
            keys = memo.pair_keys[offset : offset + count].tolist()
            sigmas = memo.pair_sigmas[offset : offset + count].tolist()
            self.similars[(key // N_ACTIONS, key % N_ACTIONS)] = [
                (decode(k // N_ACTIONS), k % N_ACTIONS, sigma) for k, sigma in zip(keys, sigmas, strict=True)
            ]

    def _def_line(self, name: str) -> None:
        return None

    def abstract(self, state: tuple[int, ...]) -> int:
        return self._answer(self.abstracts, key_of(state))

    def shaping(self, state: tuple[int, ...], action: int, next_state: tuple[int, ...]) -> float:
        return self._answer(self.shapes, (key_of(state), action, key_of(next_state)))

    def similar(self, state: tuple[int, ...], action: int) -> list[tuple[State, int, float]]:
        return self._answer(self.similars, (key_of(state), action))

    @staticmethod
    def _answer(answers: dict[Any, Any], key: Any) -> Any:
        if key not in answers:
            raise HookError("internal", "the replay reached an input the record has no answer for")
        return answers[key]


def check_answers(memo: Memo) -> None:
    """MemoError unless every recorded answer is one the contract allows."""
    lengths = (
        (memo.row_states, memo.row_values),
        (memo.shape_keys, memo.shape_next, memo.shape_values),
        (memo.sim_keys, memo.sim_offsets, memo.sim_counts),
        (memo.pair_keys, memo.pair_sigmas),
    )
    if any(len({array.size for array in group}) != 1 for group in lengths):
        raise MemoError("the record's parallel arrays differ in length")
    if memo.tile_states.size or memo.tile_offsets.size or memo.tile_pool.size:
        raise MemoError("the record has tiles for a domain without tile coding")
    pairs = N_STATES * N_ACTIONS
    within("states", memo.row_states, N_STATES, distinct=True)
    within("abstract states", memo.row_values, max(memo.row_values.size, 1))
    within("shaping keys", memo.shape_keys, pairs)
    within("next states", memo.shape_next, N_STATES)
    within("similar keys", memo.sim_keys, pairs, distinct=True)
    within("similar pairs", memo.pair_keys, pairs)
    within("similar counts", memo.sim_counts, MAX_SIMILAR_ITEMS + 1)
    if memo.sim_keys.size and (
        (memo.sim_offsets < 0).any() or (memo.sim_offsets + memo.sim_counts).max() > memo.pair_keys.size
    ):
        raise MemoError("the record's similar pairs run past the end of its pool")
    if not all(math.isfinite(v) for v in memo.shape_values.tolist()):
        raise MemoError("the record has a shaping value that is not a finite number")
    sigmas = memo.pair_sigmas
    if sigmas.size and not (np.isfinite(sigmas).all() and sigmas.min() >= 0.0 and sigmas.max() <= 1.0):
        raise MemoError("the record has a sigma outside [0, 1]")


def within(name: str, values: np.ndarray, high: int, distinct: bool = False) -> None:
    """Every value in [0, high), and (if ``distinct``) none repeated."""
    if values.size and (values.min() < 0 or values.max() >= high):
        raise MemoError(f"the record's {name} go outside 0..{high - 1}")
    if distinct and np.unique(values).size != values.size:
        raise MemoError(f"the record's {name} repeat")

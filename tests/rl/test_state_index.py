"""The state index: dense row numbers in order of first visit, stable across growth."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.rl.agents.jit import top
from app.rl.agents.state_index import (
    StateIndex,
    grown_index,
    index_full,
    key_of_row,
    new_state_index,
    row_for_key,
    row_of_key,
    rows_used,
)
from app.rl.agents.tables import EMPTY

# Keys j << 47 agree in the hash bits below 2**30 slots, so they share a home slot and
# probe past each other (and round the end of the table).
colliding = st.integers(0, 200).map(lambda j: j << 47)
keys = st.one_of(
    st.integers(0, 40),  # repeats
    st.integers(2**62 - 50, 2**62 + 50),  # huge keys near 2**62
    st.integers(0, 2**63 - 1),
    colliding,
)
ops = st.lists(st.tuples(st.sampled_from(["for", "of", "grow"]), keys), max_size=300)


@top
def rows_in_a_loop(index, ks, out):
    """row_for_key inlined into a compiled loop, as the kernels would call it."""
    for j in range(ks.size):
        out[j] = row_for_key(index, ks[j])


def pairs(index: StateIndex) -> dict[int, int]:
    """The index's stored key -> row entries."""
    held = index.keys != EMPTY
    assert np.array_equal(held, index.rows != EMPTY)
    return dict(zip(index.keys[held].tolist(), index.rows[held].tolist(), strict=True))


def checked_for(index: StateIndex, key: int) -> tuple[StateIndex, int]:
    """row_for_key after growing the index first when one more key could overflow it."""
    if index_full(index, 1):
        index = grown_index(index)
    return index, row_for_key(index, key)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from([2, 4, 8, 64]), ops)
def test_the_index_agrees_with_a_dict_that_numbers_keys_by_first_visit(capacity, steps) -> None:
    index = new_state_index(capacity)
    model: dict[int, int] = {}
    for op, key in steps:
        if op == "for":
            index, row = checked_for(index, key)
            assert row == model.setdefault(key, len(model))
        elif op == "of":
            assert row_of_key(index, key) == model.get(key, EMPTY)
        else:
            index = grown_index(index)
        assert 2 * rows_used(index) <= index.keys.size
    assert pairs(index) == model and rows_used(index) == len(model)
    assert all(row_of_key(index, key) == row for key, row in model.items())
    assert all(key_of_row(index, row) == key for key, row in model.items()), "the way back"
    with pytest.raises(IndexError):
        key_of_row(index, len(model))


def test_rows_are_numbered_in_order_of_first_visit_inside_a_compiled_loop() -> None:
    index = new_state_index(16)
    ks = np.array([7, 2**62, 7, 0, 2**62, 3 << 47, 0, 5], dtype=np.int64)
    out = np.zeros(ks.size, dtype=np.int64)
    rows_in_a_loop(index, ks, out)
    assert out.tolist() == [0, 1, 0, 2, 1, 3, 2, 4] and rows_used(index) == 5


def test_an_absent_key_has_no_row_and_looking_it_up_adds_nothing() -> None:
    index = new_state_index(8)
    assert row_of_key(index, 12345) == EMPTY
    row_for_key(index, 1)
    assert row_of_key(index, 2) == EMPTY and row_of_key(index, 2**62) == EMPTY
    assert rows_used(index) == 1 and pairs(index) == {1: 0}


def test_growth_keeps_every_row_and_the_next_key_gets_the_next_row() -> None:
    rng = np.random.default_rng(0)
    ks = rng.integers(0, 2**62, size=3000).tolist()
    index = new_state_index(2)
    rows = {}
    for key in ks:
        index, rows[key] = checked_for(index, key)
    for _ in range(3):
        index = grown_index(index)
    assert index.keys.size == 2**16 and pairs(index) == rows
    assert row_for_key(index, 2**62 + 1) == len(ks)


def test_the_full_rule_stops_inserts_while_probes_can_still_end() -> None:
    index = new_state_index(8)
    for j in range(4):  # one home slot for all: the longest probe there is
        assert not index_full(index, 4 - j)
        assert row_for_key(index, j << 47) == j
    assert not index_full(index, 0) and index_full(index, 1)
    with pytest.raises(ValueError, match="full"):
        row_for_key(index, 9 << 47)
    # Half the slots stay empty, so a lookup of an absent key still ends.
    assert int((index.keys == EMPTY).sum()) == 4
    assert row_of_key(index, 9 << 47) == EMPTY and row_for_key(index, 3 << 47) == 3
    assert rows_used(index) == 4


@settings(max_examples=50, deadline=None)
@given(st.sampled_from([2, 4, 16]), st.integers(0, 8))
def test_an_index_not_full_for_a_reserve_takes_that_many_new_keys(capacity, reserve) -> None:
    index = new_state_index(capacity)
    fresh = iter(range(1000))
    while not index_full(index, reserve):
        for _ in range(reserve):
            row_for_key(index, next(fresh) << 47)
        if reserve == 0:
            break
    assert 2 * rows_used(index) <= capacity


def test_a_negative_key_is_refused_and_never_found() -> None:
    index = new_state_index(4)
    with pytest.raises(ValueError, match=">= 0"):
        row_for_key(index, -1)
    with pytest.raises(ValueError, match=">= 0"):
        row_for_key(index, -(2**62))
    assert row_of_key(index, -1) == EMPTY and row_of_key(index, -7) == EMPTY
    assert rows_used(index) == 0 and pairs(index) == {}


@pytest.mark.parametrize("capacity", [0, 1, 3, 12])
def test_a_capacity_that_is_not_a_power_of_two_is_refused(capacity: int) -> None:
    with pytest.raises(ValueError, match="power of two"):
        new_state_index(capacity)

"""The fidelity script: its slices cover every repetition once, and split runs equal one run."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.rl.runs import RunRequest, stream
from benchmarks.fidelity import repetitions_of, slices, summary


@given(st.integers(1, 200), st.integers(1, 16))
def test_the_slices_cover_each_repetition_once_in_order(repetitions: int, jobs: int) -> None:
    parts = slices(repetitions, jobs)
    covered = [first + i for first, count in parts for i in range(count)]
    assert covered == list(range(repetitions))
    assert max(c for _, c in parts) - min(c for _, c in parts) <= 1


def test_the_repetitions_run_in_slices_are_those_of_one_run() -> None:
    base = {"domain": "soccer", "condition": "Q", "procedure": "test", "seed": 3}
    whole = next(r for r in stream(RunRequest.from_dict({**base, "repetitions": 3})) if r["type"] == "result")
    parts = [
        curve
        for first, count in slices(3, 2)
        for curve in repetitions_of({**base, "first_repetition": first, "repetitions": count})
    ]
    assert parts == whole["curves"]
    figures = summary(parts)
    assert figures["average"] == pytest.approx(whole["average"])
    assert figures["asymptotic"] == pytest.approx(whole["asymptotic"])


def test_the_summary_gives_standard_errors_over_repetitions() -> None:
    figures = summary([[1.0, 3.0], [3.0, 5.0]])
    assert (figures["average"], figures["asymptotic"]) == (3.0, 4.0)
    assert figures["average_stderr"] == pytest.approx(math.sqrt(2) / math.sqrt(2))
    assert summary([[1.0, 2.0]])["average_stderr"] == 0.0

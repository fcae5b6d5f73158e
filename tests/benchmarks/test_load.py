"""The load benchmark's machinery: the real platform, two participants, a few seconds.

Timings are not asserted (this machine is shared); only that every part of it works.
"""

from __future__ import annotations

import shutil
from typing import Any

import pytest

from benchmarks import load


def quiet(_message: Any) -> None:
    """Swallow the benchmark's progress lines and table."""


@pytest.mark.integration
@pytest.mark.skipif(shutil.which("bwrap") is None, reason="bubblewrap is not installed")
def test_two_participants_autosave_and_run_without_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    # A run every 4 s instead of 20, so that each participant starts some within the window.
    monkeypatch.setattr(load, "RUN_EVERY", 4.0)
    figures = load.run_load_benchmark(participants=2, seconds=10, log=quiet)
    assert figures["errors"] == {}
    assert figures["autosaves"] >= 2 * 3, "each saves every 2 s"
    assert figures["runs_started"] >= 2
    assert set(figures["run_outcomes"]) <= {"succeeded", "cancelled"}, "the template code runs"
    assert figures["runs_finished"] == sum(figures["run_outcomes"].values())
    saves = figures["autosave_ms"]
    assert 0 < saves["p50"] <= saves["p95"] <= saves["p99"] <= saves["max"]
    assert figures["run_start_p95_ms"] > 0
    assert figures["database"] == "sqlite" and figures["participants"] == 2 and figures["seconds"] == 10
    assert figures["target_met"] in (True, False) and figures["cores"] >= 1


def test_percentiles_are_nearest_rank() -> None:
    values = [float(v) for v in range(1, 101)]
    assert [load.percentile(values, p) for p in (50, 95, 99, 100)] == [50.0, 95.0, 99.0, 100.0]
    assert load.percentile([], 95) is None
    assert load.percentile([7.0], 50) == 7.0


@pytest.mark.integration
@pytest.mark.skipif(shutil.which("bwrap") is None, reason="bubblewrap is not installed")
def test_with_a_hostile_client_both_phases_are_measured_and_its_excess_is_refused(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(load, "RUN_EVERY", 4.0)
    figures = load.run_load_benchmark(participants=3, seconds=6, hostile=True, log=quiet)
    phases = figures["honest_autosave_ms"]
    assert set(phases) == {"without_hostile", "with_hostile"}
    assert all(phase["p50"] is not None for phase in phases.values()), "both phases autosave"
    assert figures["errors"] == {} and figures["errors_without_hostile"] == {}, "honest ones are served"
    answers = figures["hostile_answers"]
    assert answers.get("429", 0) > 0, "the hostile client's bursts are cut"
    assert answers.get("stream 429", 0) > 0, "and its extra live curves refused"
    assert figures["hostile_p95_ratio"] is None or figures["hostile_p95_ratio"] > 0

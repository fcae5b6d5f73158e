"""Mario's reference agents: the helpful ones beat Q and the flawed ones fall behind it, over
the first 2,500 games of three seeds; the helpful QS leads Q in the first batches, as the
paper's Mario QS did."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest

from benchmarks.mario_learning import measure, new_agent

REFERENCE = Path(__file__).resolve().parents[2] / "study_assets" / "reference" / "mario"
CONDITIONS = {"qs": "QS", "qr": "QR", "qa": "QA"}
SEEDS = (0, 1, 2)


@cache
def batch_means(seed: int, games: int, name: str | None) -> np.ndarray:
    """The 100-game batch means of a reference agent (None: Q) over ``games`` games."""
    source = (REFERENCE / f"{name}.py").read_text() if name else None
    condition = CONDITIONS[name[:2]] if name else "Q"
    return new_agent(seed, condition, source).play(games).reshape(-1, 100).mean(axis=1)


def means(name: str | None) -> list[float]:
    return [float(batch_means(seed, 2500, name).mean()) for seed in SEEDS]


def test_every_reference_is_tested() -> None:
    named = {"qs_run_and_fire", "qs_left_is_right", "qr_rightward", "qr_air_time", "qa_near_only"}
    named |= {"qa_obstacles_only"}
    assert {path.stem for path in REFERENCE.glob("*.py")} == named


@pytest.mark.parametrize("seed", SEEDS)
def test_the_helpful_similarity_leads_q_in_the_first_batches(seed: int) -> None:
    q, qs = batch_means(seed, 500, None), batch_means(seed, 500, "qs_run_and_fire")
    assert qs.mean() > q.mean() + 100, (q, qs)


def test_the_helpful_shaping_beats_q_on_every_seed() -> None:
    q, qr = means(None), means("qr_rightward")
    assert all(r > b + 300 for r, b in zip(qr, q, strict=True)), (q, qr)


def test_the_helpful_abstraction_beats_q_on_average() -> None:
    q, qa = means(None), means("qa_near_only")
    assert np.mean(qa) > np.mean(q) + 30, (q, qa)


@pytest.mark.parametrize("name", ["qs_left_is_right", "qr_air_time", "qa_obstacles_only"])
def test_the_flawed_ones_learn_worse_than_q(name: str) -> None:
    q, flawed = means(None), means(name)
    assert all(f < b - 100 for f, b in zip(flawed, q, strict=True)), (q, flawed)


def test_the_benchmark_reports_a_hooked_run() -> None:
    source = (REFERENCE / "qs_run_and_fire.py").read_text()
    figures = measure(200, 1, "QS", source)
    assert figures["condition"] == "QS" and figures["games"] == 200 and figures["hook_calls"] > 1000
    assert figures["states_visited"] > 100
    assert abs(figures["ticks"] - figures["mean_episode_ticks"] * 200) <= 10  # rounded to 0.1

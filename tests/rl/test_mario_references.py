"""Mario's reference QS agents: the helpful one leads Q in the first batches, as the paper's
Mario QS did, and the flawed one learns worse than Q."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchmarks.mario_learning import measure, new_agent

REFERENCE = Path(__file__).resolve().parents[2] / "study_assets" / "reference" / "mario"
HELPFUL = (REFERENCE / "qs_run_and_fire.py").read_text()
FLAWED = (REFERENCE / "qs_left_is_right.py").read_text()


def batch_means(seed: int, games: int, source: str | None) -> np.ndarray:
    agent = new_agent(seed, "QS" if source else "Q", source)
    return agent.play(games).reshape(-1, 100).mean(axis=1)


@pytest.mark.parametrize("seed", range(3))
def test_the_helpful_similarity_leads_q_in_the_first_batches(seed: int) -> None:
    q, qs = batch_means(seed, 500, None), batch_means(seed, 500, HELPFUL)
    assert qs.mean() > q.mean() + 100, (q, qs)


def test_the_flawed_similarity_learns_worse_than_q() -> None:
    for seed in range(3):
        q, qs = batch_means(seed, 2500, None), batch_means(seed, 2500, FLAWED)
        assert qs.mean() < q.mean() - 100, (seed, q.mean(), qs.mean())


def test_the_benchmark_reports_a_hooked_run() -> None:
    figures = measure(200, 1, "QS", HELPFUL)
    assert figures["condition"] == "QS" and figures["games"] == 200 and figures["hook_calls"] > 1000
    assert figures["states_visited"] > 100
    assert abs(figures["ticks"] - figures["mean_episode_ticks"] * 200) <= 10  # rounded to 0.1

"""The supervisor's clock: the participant's time starts when the child says its job started."""

from __future__ import annotations

import time

from app.rl.limits import limits_for
from tests.fixtures.pipes import feed_result_pipe
from worker.sandbox.supervisor import GRACE_SECONDS, LOADING_SECONDS, Child, Supervision
from worker.sandbox.wire import encode


def supervision() -> Supervision:
    request = {"domain": "soccer", "condition": "Q", "repetitions": 1}
    return Supervision(Child.__new__(Child), request, limits_for("soccer-v1", "test"), lambda b: None, None)


def test_the_wall_limit_counts_from_the_childs_start_not_from_its_loading() -> None:
    watched = supervision()
    loading_began = time.monotonic()
    watched.deadline = loading_began + LOADING_SECONDS + watched.limits.total_wall_seconds + GRACE_SECONDS
    time.sleep(0.2)  # the engine loads: the participant's clock has not started
    feed_result_pipe(watched, encode({"type": "started"}, watched.key))
    started = time.monotonic()
    assert watched.stopped is None
    assert watched.stream.started
    expected = started + watched.limits.total_wall_seconds + GRACE_SECONDS
    assert expected - 0.2 <= watched.deadline <= expected + 0.01


def test_a_forged_start_after_the_first_is_a_violation() -> None:
    watched = supervision()
    feed_result_pipe(watched, encode({"type": "started"}, watched.key) * 2)
    assert watched.stopped == ("failed", "violation", "a second start")

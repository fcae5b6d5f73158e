"""The result channel's lines and order, and the limits file: what the supervisor accepts."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.rl.limits import Limits, limits_for
from worker.sandbox.wire import MAX_LINE_BYTES, StreamCheck, WireFormatViolation, decode, encode

KEY = "k" * 32


def batch(repetition: int, games: int, score: float = 0.5) -> dict[str, object]:
    return {"type": "batch", "repetition": repetition, "games": games, "score": score, "t": 1.0}


@given(st.floats(allow_nan=False, allow_infinity=False), st.integers(0, 10), st.integers(1, 10**6))
def test_a_batch_survives_the_channel_and_loses_its_key(score: float, repetition: int, games: int) -> None:
    record = batch(repetition, games, score)
    assert decode(encode(record, KEY).rstrip(b"\n"), KEY) == record


@pytest.mark.parametrize(
    "line",
    [
        b"not json",
        b"[1, 2]",
        b'{"type": "nonsense"}',
        b'{"type": "batch", "score": NaN}',
        b'{"type": "result", "key": "wrong"}',
        b'{"type": "result"}',
        b"\xff\xfe",
        b'{"type": "result", "key": "' + b"k" * MAX_LINE_BYTES + b'"}',
    ],
)
def test_a_line_that_is_not_a_keyed_record_is_a_violation(line: bytes) -> None:
    with pytest.raises(WireFormatViolation):
        decode(line, KEY)


START = {"type": "started"}


def started_check() -> StreamCheck:
    check = StreamCheck(repetitions=2, points=2, batch_games=50, first=3)
    check.accept(START)
    return check


def complete_check() -> StreamCheck:
    check = started_check()
    for repetition in (3, 4):
        for games in (50, 100):
            check.accept(batch(repetition, games))
    return check


def test_batches_in_the_procedures_order_then_a_matching_result_are_complete() -> None:
    check = complete_check()
    check.accept({"type": "result", "curves": [[0.5, 0.5], [0.5, 0.5]]})
    check.check_complete()


@pytest.mark.parametrize(
    "record",
    [
        batch(3, 100),
        batch(4, 50),
        batch(3, 50, float("inf")),
        {"type": "batch", "repetition": 3, "games": 50, "score": 1.0},
    ],
)
def test_a_batch_out_of_order_or_malformed_is_a_violation(record: dict[str, object]) -> None:
    with pytest.raises(WireFormatViolation):
        started_check().accept(record)


def test_a_batch_before_the_start_and_a_second_start_are_violations() -> None:
    with pytest.raises(WireFormatViolation, match="before the child started"):
        StreamCheck(repetitions=2, points=2, batch_games=50, first=3).accept(batch(3, 50))
    check = started_check()
    check.accept(batch(3, 50))
    with pytest.raises(WireFormatViolation, match="a second start"):
        check.accept(START)


def test_extra_batches_records_after_the_end_and_forged_curves_are_violations() -> None:
    with pytest.raises(WireFormatViolation):
        complete_check().accept(batch(5, 50))
    check = complete_check()
    check.accept({"type": "result", "curves": [[0.5, 0.5], [0.5, 0.9]]})
    with pytest.raises(WireFormatViolation):
        check.check_complete()
    with pytest.raises(WireFormatViolation):
        check.accept({"type": "fault"})


def test_limits_merge_default_domain_and_procedure_and_scale_with_repetitions(tmp_path: Path) -> None:
    table = tmp_path / "limits.toml"
    table.write_text(
        "[default]\ncpu_seconds = 10\nwall_seconds = 20\nmemory_mb = 100\nprocesses = 4\n"
        "file_size_mb = 1\nopen_files = 8\ntmp_mb = 2\noutput_kb = 3\nresult_kb = 5\n"
        "startup_seconds = 1\n[d-v1]\nmemory_mb = 200\n[d-v1.test]\ncpu_seconds = 30\n"
    )
    limits = limits_for("d-v1", "test", repetitions=3, path=table)
    assert (limits.cpu_seconds, limits.wall_seconds, limits.result_kb) == (90, 60, 15)
    assert (limits.memory_mb, limits.tmp_mb, limits.total_cpu_seconds) == (200, 2, 91)
    assert limits_for("other-v1", "test", path=table).memory_mb == 100


def test_the_study_limits_exist_for_every_domain_and_procedure() -> None:
    from app.rl.domains.registry import DOMAINS

    for domain in DOMAINS.values():
        for procedure in domain.procedures:
            limits = limits_for(domain.id, procedure)
            assert limits.total_wall_seconds >= limits.total_cpu_seconds > 0


STUDY = limits_for("soccer-v1", "test").as_dict()


@pytest.mark.parametrize(
    "bad",
    [{"cpu_seconds": 1}, {**STUDY, "extra": 1}, {**STUDY, "memory_mb": -1}, {**STUDY, "processes": True}],
)
def test_limits_from_plain_data_name_what_is_wrong(bad: dict[str, object]) -> None:
    with pytest.raises(ValueError, match="limits"):
        Limits.from_dict(bad)

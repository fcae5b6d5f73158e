"""A result record with a replay of the longest kept game passes the result channel."""

from __future__ import annotations

from app.rl.frames import frame_of
from app.rl.limits import limits_for
from app.rl.replay import MAX_FRAMES
from tests.fixtures.pipes import feed_result_pipe
from worker.sandbox.supervisor import Child, Supervision
from worker.sandbox.wire import MAX_LINE_BYTES, StreamCheck, decode, encode

KEY = "k" * 32


def pursuit_test_result() -> dict[str, object]:
    """A Pursuit test's result (1,000 points) with a replay of MAX_FRAMES frames."""
    scores = [1234.56 + i / 100 for i in range(1000)]
    frames = [
        frame_of("pursuit", ((19, 19), (18, 19), (0, 0)), t=t, actions=[3, 4], prey_action=2)
        for t in range(MAX_FRAMES)
    ]
    return {
        "type": "result",
        "curves": [scores],
        "batches": [{"games": 100 * (i + 1), "score": s, "stderr": 0.0} for i, s in enumerate(scores)],
        "average": 1.0,
        "asymptotic": 1.0,
        "error": None,
        "replay": {
            "domain": "pursuit-v1",
            "frames": frames,
            "outcome": "the prey got away: no capture in 5,000 steps",
            "truncated": True,
            "moves": 5000,
        },
    }


def test_the_longest_result_with_a_replay_fits_a_line_and_the_runs_result_budget() -> None:
    record = pursuit_test_result()
    line = encode(record, KEY)
    assert len(line) < MAX_LINE_BYTES
    assert decode(line.rstrip(b"\n"), KEY) == record
    batch_lines = 1000 * 160  # one line per batch, each well under 160 bytes
    assert len(line) + batch_lines < limits_for("pursuit-v1", "test").result_kb << 10


def test_a_mario_result_with_a_timed_out_games_replay_fits_too() -> None:
    frame = {
        "t": 2999,
        "mario": [1234.5, 191.0],
        "height": 24,
        "mode": "fire",
        "facing": -1,
        "enemies": [["goomba", 1300.1, 207.0], ["goomba", 1410.7, 207.0], ["flower", 1500.0, 160.2]],
        "fireballs": [[1250.4, 180.9], [1270.4, 185.2]],
        "bonus": -1234,
        "reward": -512,
        "action": "RIGHT+JUMP+RUN",
        "changes": [[80, 9, 9]],
    }
    replay = {
        "domain": "mario-v1",
        "level": {"cells": ["000000000000011"] * 256},
        "frames": [frame] * 3001,
        "outcome": "time ran out after 3,000 ticks (a death), with -1,234 bonus points",
        "truncated": False,
        "moves": 3000,
    }
    scores = [1234.56 + i / 100 for i in range(75)]
    record = {"type": "result", "curves": [scores], "average": 1.0, "asymptotic": 1.0, "error": None}
    line = encode({**record, "replay": replay}, KEY)
    assert len(line) < MAX_LINE_BYTES
    assert len(line) + 75 * 160 < limits_for("mario-v1", "test").result_kb << 10


def test_a_replay_is_one_more_key_the_stream_check_lets_through() -> None:
    check = StreamCheck(repetitions=1, points=1, batch_games=50)
    check.accept({"type": "started"})
    check.accept({"type": "batch", "repetition": 0, "games": 50, "score": 0.5, "t": 1.0})
    check.accept({"type": "result", "curves": [[0.5]], "replay": {"domain": "soccer-v1", "frames": []}})
    check.check_complete()


def test_the_supervisor_reads_such_a_line_in_pieces_as_one_record() -> None:
    request = {"domain": "pursuit", "condition": "Q", "repetitions": 1}
    supervision = Supervision(
        Child.__new__(Child), request, limits_for("pursuit-v1", "test"), lambda batches: None, None
    )
    record = pursuit_test_result()
    feed_result_pipe(supervision, encode(record, supervision.key))
    assert supervision.stopped is None
    assert supervision.stream.final == record

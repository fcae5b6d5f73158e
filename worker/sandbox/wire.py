"""The sandbox child's channels: one JSON document in, JSON lines out.

The child writes one line per record to a dedicated pipe (never to stdout, where the
participant's prints go): ``started`` once its limits are set and its clock runs (the engine's
loading is not the participant's time), ``batch`` records as points are measured, then exactly one of
``result`` (the run, possibly with the participant's error), ``limit`` (the child stopped
itself at a limit) or ``fault`` (a platform error). The parent checks every line: a line
that is too long, not JSON, of an unknown type, out of order or after the end is a
violation that ends the run, never the worker.

Every record carries the run's key, a secret the supervisor gives the child with its job.
The participant's code runs in the child and can write to the result pipe (os.write on
each descriptor in turn finds it): without the key, what it writes is a violation, never a
batch, so it cannot forge a run that way (a perfect series and a result, then os._exit).
The key is in the child's memory: it stops forgery by code that does not go digging for it
there, not code that does (in-process, nothing can).
"""

from __future__ import annotations

import json
import math
import secrets
from dataclasses import dataclass, field
from typing import Any

MAX_LINE_BYTES = 1024 * 1024
"""Longest record line: a Pursuit test's result (1,000 points, about 57 KB) with a replay of
its longest kept game (600 frames, about 75 KB), or a Mario test's with a replay of a game
that ran out of time (3,001 frames, about 600 KB), fits with room to spare."""
STARTED = "started"
"""The child's first record: its limits are set and the participant's time runs from here."""
FINAL_TYPES = ("result", "limit", "fault")


class WireFormatViolation(Exception):
    """The child's output broke the wire format."""


def new_key() -> str:
    """A fresh key for one run's channel."""
    return secrets.token_hex(16)


def encode(record: dict[str, Any], key: str) -> bytes:
    """One record, with the run's key, as a JSON line."""
    return json.dumps({**record, "key": key}, separators=(",", ":"), allow_nan=False).encode() + b"\n"


def decode(line: bytes, key: str) -> dict[str, Any]:
    """A JSON line with the run's key as a record of a known type, key removed; else WireFormatViolation."""
    if len(line) > MAX_LINE_BYTES:
        raise WireFormatViolation(f"a line of {len(line)} bytes (at most {MAX_LINE_BYTES})")
    try:
        record = json.loads(line, parse_constant=_no_constants)
    except (ValueError, UnicodeDecodeError) as error:
        raise WireFormatViolation(f"a line that is not JSON ({error})") from None
    if not isinstance(record, dict) or record.get("type") not in (STARTED, "batch", *FINAL_TYPES):
        raise WireFormatViolation("a record of no known type")
    # As bytes: compare_digest raises on a str that is not ASCII, which a forged line may hold.
    if not secrets.compare_digest(str(record.pop("key", "")).encode(), key.encode()):
        raise WireFormatViolation("a record without the run's key (not written by the child)")
    return record


def _no_constants(name: str) -> float:
    """NaN and infinities are not JSON; refuse them."""
    raise ValueError(f"{name} is not allowed")


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass
class StreamCheck:
    """Checks that the start comes first and batch records follow in the procedure's order, each
    exactly once.

    Repetition ``first``, ``first + 1`` ... each with ``points`` batches at games
    ``batch_games, 2 * batch_games, ...``; then one final record.
    """

    repetitions: int
    points: int
    batch_games: int
    first: int = 0
    batches: list[dict[str, Any]] = field(default_factory=list)
    final: dict[str, Any] | None = None
    started: bool = False

    @property
    def expected(self) -> int:
        """How many batches a complete run has."""
        return self.repetitions * self.points

    def accept(self, record: dict[str, Any]) -> None:
        """Take the next record, or raise WireFormatViolation."""
        if self.final is not None:
            raise WireFormatViolation("a record after the final one")
        if record["type"] == STARTED:
            if self.started:
                raise WireFormatViolation("a second start")
            self.started = True
            return
        if record["type"] != "batch":
            self.final = record
            return
        self._check_batch(record)
        self.batches.append(record)

    def _check_batch(self, record: dict[str, Any]) -> None:
        if not self.started:
            raise WireFormatViolation("a batch before the child started")
        count = len(self.batches)
        if count >= self.expected:
            raise WireFormatViolation("more batches than the procedure has")
        repetition = self.first + count // self.points
        games = (count % self.points + 1) * self.batch_games
        score = record.get("score")
        if record.get("repetition") != repetition or record.get("games") != games:
            raise WireFormatViolation(
                f"batch {record.get('repetition')}/{record.get('games')} where {repetition}/{games} was due"
            )
        if not (isinstance(score, int | float) and not isinstance(score, bool) and math.isfinite(score)):
            raise WireFormatViolation(f"a batch score that is not a finite number: {score!r}")
        if not isinstance(record.get("t"), int | float):
            raise WireFormatViolation("a batch without its time")

    def check_complete(self) -> None:
        """A successful result must follow every batch of the procedure."""
        if len(self.batches) != self.expected:
            raise WireFormatViolation(f"{len(self.batches)} batches of {self.expected}")
        result = self.final or {}
        curves = result.get("curves")
        if not isinstance(curves, list) or len(curves) != self.repetitions:
            raise WireFormatViolation("a result without one curve per repetition")
        scores = [b["score"] for b in self.batches]
        if [s for curve in curves for s in curve] != scores:
            raise WireFormatViolation("a result whose curves differ from its batches")

"""Runs of a participant's agent: a test run, or an evaluation made of repetition runs, and their curves.

JSON columns are assigned whole (``run.result = {...}``): a change made inside a stored dict
is not tracked and would not be saved.
"""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import (
    BigInteger,
    CheckConstraint,
    Double,
    ForeignKey,
    Index,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import Mapped, mapped_column, relationship

from app.core.db import utcnow
from app.models.base import Base, json_type, one_of


class RunKind(StrEnum):
    """What a run is for."""

    TEST = "test"
    """The participant's own test run, from the editor."""
    REPETITION = "repetition"
    """One repetition of an evaluation."""


class RunStatus(StrEnum):
    """Where a run is in its life."""

    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"


class EvaluationStatus(StrEnum):
    """Where an evaluation is: running until all its repetitions have finished."""

    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"


class Evaluation(Base):
    """An agent evaluated over several repetition runs; result aggregates their curves."""

    __tablename__ = "evaluations"
    __table_args__ = (CheckConstraint(one_of("status", EvaluationStatus), name="status"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    status: Mapped[str] = mapped_column(String(16), default=EvaluationStatus.RUNNING.value)
    domain: Mapped[str] = mapped_column(String(32))
    """A versioned domain id, such as pursuit-v1."""
    condition: Mapped[str] = mapped_column(String(16))
    procedure: Mapped[str] = mapped_column(String(32))
    seed: Mapped[int] = mapped_column(BigInteger)
    repetitions: Mapped[int]
    """How many repetition runs make the evaluation."""
    request: Mapped[dict[str, Any]] = mapped_column(json_type())
    """The whole run request, as plain data."""
    source: Mapped[str | None] = mapped_column(Text)
    source_sha256: Mapped[str | None] = mapped_column(String(64))
    engine_version: Mapped[str] = mapped_column(String(64))
    submission_id: Mapped[int | None] = mapped_column(
        ForeignKey("submissions.id", ondelete="SET NULL"), index=True
    )
    """The submission evaluated, if any (a reference agent has none, nor a QRS built from two)."""
    study_id: Mapped[int | None] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), index=True)
    """The study whose final evaluation this is (None: an evaluation on its own)."""
    participant_id: Mapped[int | None] = mapped_column(ForeignKey("participants.id", ondelete="CASCADE"))
    """Whose agent it is; None for the group's baseline."""
    group_key: Mapped[str | None] = mapped_column(String(64))
    agent: Mapped[str | None] = mapped_column(String(16))
    """The agent the study's evaluation_agents name: Q (the baseline), QA, QR, QS or QRS."""
    origin: Mapped[dict[str, Any] | None] = mapped_column(json_type())
    """Where the code came from: the submissions and their SHA-256, and for a QRS built from QR
    and QS, both and what the merge renamed."""
    result: Mapped[dict[str, Any] | None] = mapped_column(json_type())
    """The aggregate over the repetitions."""
    error_message: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    finished_at: Mapped[datetime | None]

    runs: Mapped[list[Run]] = relationship(
        back_populates="evaluation",
        cascade="all, delete-orphan",
        passive_deletes=True,
        order_by=lambda: Run.repetition,
    )


class Run(Base):
    """One run of an agent by one procedure, in a sandbox, with its limits and outcome."""

    __tablename__ = "runs"
    __table_args__ = (
        CheckConstraint(one_of("kind", RunKind), name="kind"),
        CheckConstraint(one_of("status", RunStatus), name="status"),
        # One row per repetition: enqueueing an evaluation twice cannot double its runs.
        UniqueConstraint("evaluation_id", "repetition"),
        # The worker's sweeps: stale running runs, long-queued runs.
        Index("ix_runs_status_heartbeat_at", "status", "heartbeat_at"),
        # A participant's active run, shown on every page of their session.
        Index("ix_runs_session_id_status", "session_id", "status"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    kind: Mapped[str] = mapped_column(String(16))
    status: Mapped[str] = mapped_column(String(16), default=RunStatus.QUEUED.value)
    session_id: Mapped[int | None] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    """The participant's session of a test run."""
    evaluation_id: Mapped[int | None] = mapped_column(ForeignKey("evaluations.id", ondelete="CASCADE"))
    repetition: Mapped[int | None]
    """Which repetition of the evaluation this run is, from 0."""
    domain: Mapped[str] = mapped_column(String(32))
    condition: Mapped[str] = mapped_column(String(16))
    procedure: Mapped[str] = mapped_column(String(32))
    seed: Mapped[int] = mapped_column(BigInteger)
    request: Mapped[dict[str, Any]] = mapped_column(json_type())
    """The full run request sent to the sandbox."""
    source: Mapped[str | None] = mapped_column(Text)
    source_sha256: Mapped[str | None] = mapped_column(String(64))
    engine_version: Mapped[str] = mapped_column(String(64))
    limits: Mapped[dict[str, Any]] = mapped_column(json_type())
    sandbox: Mapped[str | None] = mapped_column(String(255))
    """How it ran, such as "bubblewrap 0.8.0" or "none (development setting)"."""
    attempt: Mapped[int] = mapped_column(default=0)
    worker: Mapped[str | None] = mapped_column(String(255))
    """host:pid of the worker process running it."""
    cancel_requested: Mapped[bool] = mapped_column(default=False)
    queued_at: Mapped[datetime] = mapped_column(default=utcnow)
    started_at: Mapped[datetime | None]
    heartbeat_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]
    error_kind: Mapped[str | None] = mapped_column(String(64))
    error_message: Mapped[str | None] = mapped_column(Text)
    error_line: Mapped[int | None]
    error_function: Mapped[str | None] = mapped_column(String(255))
    error_detail: Mapped[str | None] = mapped_column(Text)
    """Platform-side detail for researchers; never shown to participants."""
    result: Mapped[dict[str, Any] | None] = mapped_column(json_type())
    average: Mapped[float | None] = mapped_column(Double)
    asymptotic: Mapped[float | None] = mapped_column(Double)

    evaluation: Mapped[Evaluation | None] = relationship(back_populates="runs")
    batches: Mapped[list[RunBatch]] = relationship(
        back_populates="run",
        cascade="all, delete-orphan",
        passive_deletes=True,
        order_by=lambda: (RunBatch.repetition, RunBatch.index),
    )

    def participant_error(self) -> dict[str, Any] | None:
        """What the participant sees of the run's error (never the platform's detail)."""
        if self.error_kind is None:
            return None
        return {"kind": self.error_kind, "message": self.error_message, "line": self.error_line}

    @property
    def has_replay(self) -> bool:
        """True when the run's result carries a game to watch."""
        return bool(self.result and self.result.get("replay"))


class RunBatch(Base):
    """One point of a run's learning curve, stored as the sandbox emits it."""

    __tablename__ = "run_batches"
    # Its index also serves every lookup by run_id.
    __table_args__ = (UniqueConstraint("run_id", "repetition", "index"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"))
    repetition: Mapped[int]
    index: Mapped[int]
    """The point's position in its repetition, from 0."""
    games: Mapped[int]
    """Games played when the point was measured."""
    score: Mapped[float] = mapped_column(Double)
    emitted_at: Mapped[datetime]
    """When the sandbox child emitted the point."""
    stored_at: Mapped[datetime] = mapped_column(default=utcnow)

    run: Mapped[Run] = relationship(back_populates="batches")

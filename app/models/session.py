"""A participant's study sessions: one condition each, with its deadline, code history and submission."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum

from sqlalchemy import CheckConstraint, ForeignKey, Index, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from app.core.db import utcnow
from app.models.base import Base, one_of


class SessionStatus(StrEnum):
    """Where a session is."""

    WAITING = "waiting"
    """Planned; opens at ``opens_at``."""
    OPEN = "open"
    """Open, tutorial not finished yet."""
    EDITING = "editing"
    """The editor and its clock are running."""
    SUBMITTED = "submitted"
    """Code submitted; questionnaires may follow."""
    DONE = "done"
    """Questionnaires answered."""


class SnapshotReason(StrEnum):
    """Why a code snapshot was stored."""

    AUTOSAVE = "autosave"
    RUN = "run"
    SUBMIT = "submit"


class StudySession(Base):
    """One session of one participant: a condition, a clock, the code history."""

    __tablename__ = "sessions"
    __table_args__ = (
        CheckConstraint(one_of("status", SessionStatus), name="status"),
        UniqueConstraint("participant_id", "number"),
        # The deadline scheduler looks for running clocks past their deadline.
        Index("ix_sessions_status_deadline_at", "status", "deadline_at"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id", ondelete="CASCADE"))
    number: Mapped[int]
    """1, 2, ...: the session's place in the participant's order."""
    domain: Mapped[str] = mapped_column(String(32))
    condition: Mapped[str] = mapped_column(String(16))
    status: Mapped[str] = mapped_column(String(16), default=SessionStatus.WAITING.value)
    opens_at: Mapped[datetime | None]
    """None until the previous session is done."""
    started_at: Mapped[datetime | None]
    """When the editor was first shown."""
    time_limit_seconds: Mapped[int | None]
    """None: no time limit."""
    deadline_at: Mapped[datetime | None]
    """Stored on the server: the clock survives refreshes, crashes and other machines."""
    paused_at: Mapped[datetime | None]
    """While paused by a researcher; the deadline moves by the pause's length on resume."""
    paused_seconds: Mapped[float] = mapped_column(default=0.0)
    submitted_at: Mapped[datetime | None]
    auto_submitted: Mapped[bool] = mapped_column(default=False)
    last_seq: Mapped[int] = mapped_column(default=0)
    """The highest autosave sequence number stored; older saves arriving late are ignored."""

    snapshots: Mapped[list[CodeSnapshot]] = relationship(
        back_populates="session",
        order_by=lambda: CodeSnapshot.id,
        cascade="all, delete-orphan",
        passive_deletes=True,
    )
    submission: Mapped[Submission | None] = relationship(back_populates="session")


class CodeSnapshot(Base):
    """The participant's code at one moment: the editing history is data on designer effort."""

    __tablename__ = "code_snapshots"
    __table_args__ = (
        CheckConstraint(one_of("reason", SnapshotReason), name="reason"),
        Index("ix_code_snapshots_session_id_id", "session_id", "id"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    seq: Mapped[int]
    """The browser's sequence number for this save."""
    reason: Mapped[str] = mapped_column(String(16))
    source: Mapped[str] = mapped_column(Text)
    sha256: Mapped[str] = mapped_column(String(64))
    saved_at: Mapped[datetime] = mapped_column(default=utcnow)

    session: Mapped[StudySession] = relationship(back_populates="snapshots")


class Submission(Base):
    """A session's final code: submitted by the participant, or at the deadline by the platform."""

    __tablename__ = "submissions"

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"), unique=True)
    snapshot_id: Mapped[int | None] = mapped_column(ForeignKey("code_snapshots.id"))
    source: Mapped[str] = mapped_column(Text)
    sha256: Mapped[str] = mapped_column(String(64))
    automatic: Mapped[bool] = mapped_column(default=False)
    """True when the deadline submitted the last saved code."""
    submitted_at: Mapped[datetime] = mapped_column(default=utcnow)

    session: Mapped[StudySession] = relationship(back_populates="submission")

"""Participants (pseudonymous), their consent and their demographics."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import CheckConstraint, ForeignKey, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from app.core.db import utcnow
from app.models.base import Base, json_type, one_of


class Page(StrEnum):
    """A page a participant can be on; the flow's table orders them and says what each does."""

    CONSENT = "consent"
    DEMOGRAPHICS = "demographics"
    ORDER = "order"
    TUTORIAL = "tutorial"
    EDITOR = "editor"
    TLX = "tlx"
    LIKERT = "likert"
    WAIT = "wait"
    DEBRIEF = "debrief"
    DONE = "done"
    WITHDRAWN = "withdrawn"


class Participant(Base):
    """A participant of one study version, known only by a code; ``page`` is where they are."""

    __tablename__ = "participants"
    __table_args__ = (
        CheckConstraint(one_of("page", Page), name="page"),
        # The balancing counts enrolments per group and order.
        UniqueConstraint("study_version_id", "enrolment"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    study_version_id: Mapped[int] = mapped_column(ForeignKey("study_versions.id"), index=True)
    code_digest: Mapped[str] = mapped_column(String(64), unique=True)
    """Of the short code typed on a lab machine (security.code_digest); the code is never stored."""
    token_sha256: Mapped[str] = mapped_column(String(64), unique=True)
    """Of the personal link's secret; the secret itself is never stored."""
    enrolment: Mapped[int]
    """1, 2, ... within the study version: the order of enrolment."""
    group_key: Mapped[str] = mapped_column(String(64))
    condition_order: Mapped[list[str]] = mapped_column(json_type())
    """The conditions of sessions 1, 2, ... for this participant."""
    order_index: Mapped[int]
    """Which of the scheme's orders (permutation or Latin-square row) was assigned."""
    page: Mapped[str] = mapped_column(String(16), default=Page.CONSENT.value)
    """Where the participant is: a Page; only the flow moves it."""
    session_number: Mapped[int] = mapped_column(default=1)
    """The session the participant is in or waiting for."""
    enrolled_at: Mapped[datetime] = mapped_column(default=utcnow)
    withdrawn_at: Mapped[datetime | None]
    excluded_at: Mapped[datetime | None]
    """When a researcher excluded the participant from the analysis (they may go on as before)."""
    excluded_reason: Mapped[str | None] = mapped_column(String(1000))
    last_seen_at: Mapped[datetime | None]
    deleted_at: Mapped[datetime | None]
    """When the participant's data was deleted on their request; the row stays as a tombstone,
    so that the study's counts and the audit log's rows about them still add up."""
    session_epoch: Mapped[int] = mapped_column(default=0, server_default="0")
    """Signed-in cookies carry it; signing out (on a shared lab machine) increments it."""

    consent: Mapped[Consent | None] = relationship(back_populates="participant")
    demographics: Mapped[Demographics | None] = relationship(back_populates="participant")

    @property
    def pseudonym(self) -> str:
        """How researchers' pages and exports name the participant: not their code, which signs in."""
        return f"P{self.id:04d}"


class Consent(Base):
    """A participant's consent: which text version they agreed to, and when."""

    __tablename__ = "consents"

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(
        ForeignKey("participants.id", ondelete="CASCADE"), unique=True
    )
    version: Mapped[str] = mapped_column(String(64))
    text_sha256: Mapped[str] = mapped_column(String(64))
    agreed_at: Mapped[datetime] = mapped_column(default=utcnow)

    participant: Mapped[Participant] = relationship(back_populates="consent")


class Demographics(Base):
    """Asked once; every answer may be left blank (NULL)."""

    __tablename__ = "demographics"

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(
        ForeignKey("participants.id", ondelete="CASCADE"), unique=True
    )
    age: Mapped[int | None]
    gender: Mapped[str | None] = mapped_column(String(64))
    degree: Mapped[str | None] = mapped_column(String(64))
    major: Mapped[str | None] = mapped_column(String(255))
    rl_experience: Mapped[str | None] = mapped_column(String(64))
    extra: Mapped[dict[str, Any] | None] = mapped_column(json_type())
    comment: Mapped[str | None] = mapped_column(Text)
    submitted_at: Mapped[datetime] = mapped_column(default=utcnow)

    participant: Mapped[Participant] = relationship(back_populates="demographics")

"""Page events (every page's entry and submit time) and the audit log of researchers' actions."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import ForeignKey, Index, String
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import utcnow
from app.models.base import Base, json_type


class PageEvent(Base):
    """A participant's visit to one page: when they entered it and when they submitted it."""

    __tablename__ = "page_events"
    __table_args__ = (Index("ix_page_events_participant_id_id", "participant_id", "id"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id", ondelete="CASCADE"))
    session_id: Mapped[int | None] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    page: Mapped[str] = mapped_column(String(16))
    entered_at: Mapped[datetime] = mapped_column(default=utcnow)
    submitted_at: Mapped[datetime | None]


class AuditEvent(Base):
    """Who changed what, when: every action that changes a study, a participant or a session."""

    __tablename__ = "audit_events"

    id: Mapped[int] = mapped_column(primary_key=True)
    at: Mapped[datetime] = mapped_column(default=utcnow, index=True)
    actor: Mapped[str] = mapped_column(String(128))
    """"researcher:<id>", "participant:<code>", "scheduler" or "cli"."""
    action: Mapped[str] = mapped_column(String(64))
    study_version_id: Mapped[int | None] = mapped_column(ForeignKey("study_versions.id"))
    participant_id: Mapped[int | None] = mapped_column(
        ForeignKey("participants.id", ondelete="CASCADE"), index=True
    )
    session_id: Mapped[int | None] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    reason: Mapped[str | None] = mapped_column(String(1000))
    detail: Mapped[dict[str, Any] | None] = mapped_column(json_type())

"""Researchers who sign in to run studies, with a role."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum

from sqlalchemy import CheckConstraint, ForeignKey, String
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import utcnow
from app.models.base import Base, one_of


class Role(StrEnum):
    """What a researcher may do: an assistant may pause a clock but not export."""

    ADMINISTRATOR = "administrator"
    RESEARCHER = "researcher"
    ASSISTANT = "assistant"


class Researcher(Base):
    """A researcher's account; the password is stored as a scrypt hash only."""

    __tablename__ = "researchers"
    __table_args__ = (CheckConstraint(one_of("role", Role), name="role"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    username: Mapped[str] = mapped_column(String(64), unique=True)
    password_hash: Mapped[str] = mapped_column(String(255))
    role: Mapped[str] = mapped_column(String(16), default=Role.RESEARCHER.value)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    last_login_at: Mapped[datetime | None]
    session_epoch: Mapped[int] = mapped_column(default=0, server_default="0")
    """Signed in cookies carry it; signing out increments it, so every copy of them stops working."""


class StudyAssistant(Base):
    """An assistant's assignment to a study: its monitor and session controls are theirs."""

    __tablename__ = "study_assistants"

    researcher_id: Mapped[int] = mapped_column(
        ForeignKey("researchers.id", ondelete="CASCADE"), primary_key=True
    )
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), primary_key=True)
    assigned_at: Mapped[datetime] = mapped_column(default=utcnow)

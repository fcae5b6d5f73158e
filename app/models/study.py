"""Studies and their frozen versions: the study file a participant was enrolled under never changes."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import ForeignKey, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from app.core.db import utcnow
from app.models.base import Base, json_type


class Study(Base):
    """A study, known by its slug; its content lives in its versions."""

    __tablename__ = "studies"

    id: Mapped[int] = mapped_column(primary_key=True)
    slug: Mapped[str] = mapped_column(String(64), unique=True)
    title: Mapped[str] = mapped_column(String(255))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    versions: Mapped[list[StudyVersion]] = relationship(
        back_populates="study", order_by=lambda: StudyVersion.number, cascade="all, delete-orphan"
    )


class StudyVersion(Base):
    """One validated study file; frozen (immutable) once a participant is enrolled under it."""

    __tablename__ = "study_versions"
    __table_args__ = (UniqueConstraint("study_id", "number"), UniqueConstraint("study_id", "sha256"))

    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"))
    number: Mapped[int]
    """1, 2, ... in the order loaded."""
    definition: Mapped[dict[str, Any]] = mapped_column(json_type())
    """The validated study file as plain data."""
    source: Mapped[str] = mapped_column(Text)
    """The study file's text as loaded, comments included."""
    sha256: Mapped[str] = mapped_column(String(64))
    """Of the validated definition: loading the same study twice makes no new version."""
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    frozen_at: Mapped[datetime | None]
    """When the first participant was enrolled; from then on the version is never edited."""

    study: Mapped[Study] = relationship(back_populates="versions")

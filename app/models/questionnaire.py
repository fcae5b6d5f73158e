"""Questionnaire answers after a session: the NASA-TLX response and the Likert answers.

Unanswered items are stored as NULL, never as a number. JSON columns are assigned whole.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import CheckConstraint, Double, ForeignKey, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import utcnow
from app.models.base import Base, json_type

TLX_SCALE_KEYS = ("mental", "physical", "temporal", "performance", "effort", "frustration")
"""The six TLX rating columns, in the questionnaire's order."""


def on_tick(column: str) -> str:
    """A CHECK expression: column is NULL or one of the 21 ticks 0, 5, ..., 100."""
    return f"{column} IS NULL OR ({column} BETWEEN 0 AND 100 AND {column} % 5 = 0)"


def within(column: str, low: int, high: int) -> str:
    """A CHECK expression: column is NULL or between low and high."""
    return f"{column} IS NULL OR {column} BETWEEN {low} AND {high}"


class TlxResponse(Base):
    """One session's NASA-TLX: six ratings on 21-tick lines, and the pairwise weights if asked."""

    __tablename__ = "tlx_responses"
    __table_args__ = (
        *(CheckConstraint(on_tick(key), name=f"{key}_tick") for key in TLX_SCALE_KEYS),
        CheckConstraint(within("raw_score", 0, 100), name="raw_score"),
        CheckConstraint(within("weighted_score", 0, 100), name="weighted_score"),
        CheckConstraint("weighted_score IS NULL OR weighted", name="weighted_score_weighted"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"), unique=True)
    """The session rated; one response per session."""
    mental: Mapped[int | None]
    """Mental Demand, 0-100 in steps of 5; NULL when left blank."""
    physical: Mapped[int | None]
    """Physical Demand."""
    temporal: Mapped[int | None]
    """Temporal Demand."""
    performance: Mapped[int | None]
    """Performance: 0 is "Perfect", 100 is "Failure"."""
    effort: Mapped[int | None]
    """Effort."""
    frustration: Mapped[int | None]
    """Frustration."""
    widget: Mapped[str] = mapped_column(String(32))
    """The widget that collected the ratings, such as ticks-21-v1."""
    weighted: Mapped[bool] = mapped_column(default=False)
    """Whether the 15 pairwise comparisons were asked."""
    pair_choices: Mapped[list[dict[str, Any]] | None] = mapped_column(json_type())
    """Every pair as shown: [{"position", "left", "right", "chosen"}], chosen null when skipped."""
    weights: Mapped[dict[str, int] | None] = mapped_column(json_type())
    """Times each scale was chosen (0-5); they sum to the number of pairs answered, 15 when all were."""
    raw_score: Mapped[float | None] = mapped_column(Double)
    """Mean of the six ratings; NULL unless all six were answered (a mean of fewer is another measure)."""
    weighted_score: Mapped[float | None] = mapped_column(Double)
    """sum(rating x weight) / 15; NULL unless all six ratings and all 15 choices were given."""
    started_at: Mapped[datetime | None]
    """When the page was first shown."""
    submitted_at: Mapped[datetime] = mapped_column(default=utcnow)

    @property
    def ratings(self) -> dict[str, int | None]:
        """The six ratings by scale key."""
        return {key: getattr(self, key) for key in TLX_SCALE_KEYS}


class LikertAnswer(Base):
    """One Likert item's answer in one session, with the instrument version it was asked from."""

    __tablename__ = "likert_answers"
    __table_args__ = (
        CheckConstraint(within("raw_value", 1, 10), name="raw_value"),
        CheckConstraint("position >= 0", name="position"),
        # Its index also serves every lookup by session_id.
        UniqueConstraint("session_id", "item_key"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    instrument_version: Mapped[str] = mapped_column(String(64))
    """The version of the study's Likert instrument the item came from."""
    item_key: Mapped[str] = mapped_column(String(64))
    position: Mapped[int]
    """The item's place on the page, from 0."""
    raw_value: Mapped[int | None]
    """The answer as given, 1-10 from the left anchor; NULL when left blank. Never reversed."""
    reverse_keyed: Mapped[bool] = mapped_column(default=False)
    """True when 10 means less of the construct; analysis reverses it (11 - raw_value)."""
    submitted_at: Mapped[datetime] = mapped_column(default=utcnow)

"""What researchers add to a participant's record: interview answers and tags on submissions."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import ForeignKey, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import utcnow
from app.models.base import Base


class InterviewAnswer(Base):
    """A participant's answer to one of the study's interview questions, as a researcher typed it."""

    __tablename__ = "interview_answers"
    __table_args__ = (UniqueConstraint("participant_id", "question_key"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id", ondelete="CASCADE"))
    question_key: Mapped[str] = mapped_column(String(64))
    question: Mapped[str] = mapped_column(Text)
    """The question's wording when it was answered (the study file may be reloaded)."""
    answer: Mapped[str] = mapped_column(Text)
    researcher_id: Mapped[int | None] = mapped_column(ForeignKey("researchers.id", ondelete="SET NULL"))
    updated_at: Mapped[datetime] = mapped_column(default=utcnow)


class SubmissionTag(Base):
    """A researcher's tag on a submission, such as the kind of similarity it expresses."""

    __tablename__ = "submission_tags"
    __table_args__ = (UniqueConstraint("submission_id", "tag"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    submission_id: Mapped[int] = mapped_column(ForeignKey("submissions.id", ondelete="CASCADE"), index=True)
    tag: Mapped[str] = mapped_column(String(64))
    note: Mapped[str | None] = mapped_column(String(1000))
    researcher_id: Mapped[int | None] = mapped_column(ForeignKey("researchers.id", ondelete="SET NULL"))
    tagged_at: Mapped[datetime] = mapped_column(default=utcnow)

"""Page events (every page's entry and submit time) and the audit log of researchers' actions."""

from __future__ import annotations

import json
from datetime import datetime
from typing import Any

from sqlalchemy import ForeignKey, Index, String, event, select, text, update
from sqlalchemy.orm import Mapped, Session, UOWTransaction, mapped_column
from sqlalchemy.orm.attributes import set_committed_value

from app.core.db import utcnow
from app.core.hashing import text_sha256
from app.core.timestamps import iso_utc
from app.models.base import Base, json_type

AUDIT_CHAIN_LOCK = 0x5A55_1AB0
"""PostgreSQL advisory lock taken by a transaction that adds audit rows: the chain has one end."""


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
    """Who changed what, when: every action that changes a study, a participant or a session;
    each row carries the digest of the one before it, so that an edit shows."""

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
    session_id: Mapped[int | None]
    """The session the action was about. Not a foreign key: deleting a participant's sessions on
    request must not delete (or change) the audit rows about them, which would break the chain."""
    reason: Mapped[str | None] = mapped_column(String(1000))
    detail: Mapped[dict[str, Any] | None] = mapped_column(json_type())
    prev_sha256: Mapped[str | None] = mapped_column(String(64))
    """The digest of the row before it in the chain (None for the first)."""
    sha256: Mapped[str | None] = mapped_column(String(64))
    """Of this row's fields and prev_sha256: editing a row, or removing one, breaks the chain
    there. None only on rows written before the chain began (migration 0007)."""

    def digest(self) -> str:
        """What sha256 must be for the row as it now reads."""
        fields = {
            "at": iso_utc(self.at),
            "actor": self.actor,
            "action": self.action,
            "study_version_id": self.study_version_id,
            "participant_id": self.participant_id,
            "session_id": self.session_id,
            "reason": self.reason,
            "detail": self.detail,
            "prev": self.prev_sha256,
        }
        return text_sha256(json.dumps(fields, sort_keys=True, separators=(",", ":")))


def new_audit_rows(session: Session) -> list[AuditEvent]:
    """The audit rows the session is adding."""
    return [row for row in session.new if isinstance(row, AuditEvent)]


@event.listens_for(Session, "before_flush")
def hold_the_audit_chain(session: Session, flush_context: UOWTransaction, instances: object) -> None:
    """Before audit rows are inserted, take the chain's end for this transaction (PostgreSQL;
    SQLite has one writer anyway), so that their ids follow the rows they link to."""
    rows = new_audit_rows(session)
    if not rows:
        return
    connection = session.connection()
    if connection.dialect.name == "postgresql":
        connection.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": AUDIT_CHAIN_LOCK})
    for row in rows:
        if row.at is None:
            row.at = utcnow()


@event.listens_for(Session, "after_flush")
def chain_audit_rows(session: Session, flush_context: UOWTransaction) -> None:
    """Link the inserted audit rows, in id order, to the chain's end."""
    rows = sorted(new_audit_rows(session), key=lambda row: row.id)
    if not rows:
        return
    connection = session.connection()
    previous = connection.execute(
        select(AuditEvent.sha256)
        .where(AuditEvent.id < rows[0].id, AuditEvent.sha256.is_not(None))
        .order_by(AuditEvent.id.desc())
        .limit(1)
    ).scalar()
    for row in rows:
        set_committed_value(row, "prev_sha256", previous)
        digest = row.digest()
        connection.execute(
            update(AuditEvent).where(AuditEvent.id == row.id).values(prev_sha256=previous, sha256=digest)
        )
        set_committed_value(row, "sha256", digest)
        previous = digest

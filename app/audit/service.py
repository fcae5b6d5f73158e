"""Reading the audit log: filters, pages, the CSV's rows, and the check of its chain."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass

from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session

from app.core.timestamps import iso_utc
from app.models import AuditEvent, Study, StudyVersion

CSV_FIELDS = (
    "id",
    "at",
    "actor",
    "action",
    "study",
    "version",
    "participant",
    "session_id",
    "reason",
    "detail",
    "sha256",
)


@dataclass(frozen=True)
class Filters:
    """What the log is narrowed to; empty strings mean any."""

    action: str = ""
    actor: str = ""
    study: str = ""


def filtered(filters: Filters) -> Select[AuditEvent, str, int]:
    """The log's rows (with their study's slug and version number) that the filters keep."""
    query = (
        select(AuditEvent, Study.slug, StudyVersion.number)
        .outerjoin(StudyVersion, StudyVersion.id == AuditEvent.study_version_id)
        .outerjoin(Study, Study.id == StudyVersion.study_id)
    )
    if filters.action:
        query = query.where(AuditEvent.action == filters.action)
    if filters.actor:
        query = query.where(AuditEvent.actor == filters.actor)
    if filters.study:
        query = query.where(Study.slug == filters.study)
    return query


def log_page(
    db: Session, filters: Filters, page: int, per_page: int
) -> tuple[list[tuple[AuditEvent, str | None, int | None]], int]:
    """One page of the filtered log, newest first, and how many rows it has in all."""
    query = filtered(filters)
    total = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = db.execute(query.order_by(AuditEvent.id.desc()).offset((page - 1) * per_page).limit(per_page))
    return [(event, slug, number) for event, slug, number in rows.all()], int(total)


def choices(db: Session) -> dict[str, list[str]]:
    """The actions, actors and studies the log holds (for the filter's menus)."""
    return {
        "action": list(db.scalars(select(AuditEvent.action).distinct().order_by(AuditEvent.action))),
        "actor": list(db.scalars(select(AuditEvent.actor).distinct().order_by(AuditEvent.actor))),
        "study": list(db.scalars(select(Study.slug).order_by(Study.slug))),
    }


def csv_rows(db: Session, filters: Filters) -> Iterator[dict[str, object]]:
    """The filtered log, oldest first, one dict per CSV row."""
    for event, slug, number in db.execute(filtered(filters).order_by(AuditEvent.id)).yield_per(1000):
        yield {
            "id": event.id,
            "at": iso_utc(event.at),
            "actor": event.actor,
            "action": event.action,
            "study": slug or "",
            "version": number or "",
            "participant": f"P{event.participant_id:04d}" if event.participant_id else "",
            "session_id": event.session_id or "",
            "reason": event.reason or "",
            "detail": json.dumps(event.detail, sort_keys=True) if event.detail is not None else "",
            "sha256": event.sha256 or "",
        }


@dataclass(frozen=True)
class ChainCheck:
    """What the check of the chain found."""

    chained: int
    """Rows on the chain."""
    unchained: int
    """Rows from before the chain began."""
    broken_at: int | None
    """The id of the first row whose digest or link does not hold, if any."""


def check_chain(db: Session) -> ChainCheck:
    """Walk the log in id order: every row after the chain began must link to the one before
    it and hash to its digest; a row edited or removed breaks it there."""
    previous: str | None = None
    chained = unchained = 0
    for event in db.scalars(select(AuditEvent).order_by(AuditEvent.id)).yield_per(1000):
        if event.sha256 is None and chained == 0:
            unchained += 1
            continue
        if event.sha256 is None or event.prev_sha256 != previous or event.digest() != event.sha256:
            return ChainCheck(chained, unchained, event.id)
        chained += 1
        previous = event.sha256
    return ChainCheck(chained, unchained, None)

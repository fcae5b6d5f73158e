"""The live monitor of a study's participants: its page, and the data its script refreshes it with."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Query, Request
from fastapi.responses import Response
from sqlalchemy import select

from app.core.db import utcnow
from app.core.listings import page_count
from app.core.security import verify_csrf
from app.core.templating import render
from app.core.timestamps import iso_utc
from app.deps import DbDep, SettingsDep, StudyStaff
from app.models import Study
from app.monitor import service

router = APIRouter(prefix="/researcher/studies/{slug}", dependencies=[Depends(verify_csrf)])

MONITOR_ROWS = 100
"""Participants on one page of the monitor."""


def monitor_data(
    slug: str,
    researcher: StudyStaff,
    db: DbDep,
    settings: SettingsDep,
    status: Annotated[str, Query(max_length=32)] = "",
    page: Annotated[int, Query(ge=1, le=10**6)] = 1,
) -> dict[str, object]:
    """What the monitor shows: a page of participants (filtered by status), how many there are,
    the worker side; the page and its refresh both take it."""
    if status and status not in service.STATUSES:
        raise HTTPException(400, f"No status {status!r}; one of {', '.join(service.STATUSES)}.")
    if db.scalar(select(Study.id).where(Study.slug == slug)) is None:
        raise HTTPException(404, f"No study {slug!r} is loaded.")
    rows, total = service.monitor_page(db, slug, status, page, MONITOR_ROWS)
    return {
        "rows": [row.as_dict() for row in rows],
        "total": total,
        "page": page,
        "pages": page_count(total, MONITOR_ROWS),
        "status": status,
        "queue": service.queue_status(db, settings.worker_silent_after_seconds),
        "at": iso_utc(utcnow()),
    }


MonitorData = Annotated[dict[str, object], Depends(monitor_data)]


@router.get("/monitor")
def monitor(request: Request, slug: str, researcher: StudyStaff, data: MonitorData) -> Response:
    """The live monitor: its first page drawn by the server, then refreshed by the page's script."""
    context = {
        "researcher": researcher,
        "slug": slug,
        "status": data["status"],
        "statuses": service.STATUSES,
        "data": data,
    }
    return render(request, "monitor/monitor.html", context)


@router.get("/monitor.json")
def monitor_json(data: MonitorData) -> dict[str, object]:
    """The monitor's rows and the worker side, for the page's refresh every 2 s."""
    return data

"""The audit log's page and its CSV, for researchers and administrators."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import Response

from app.audit import service
from app.core.listings import csv_download, page_count
from app.core.security import verify_csrf
from app.core.templating import render
from app.deps import DbDep, ManagingResearcher

router = APIRouter(prefix="/researcher/audit", dependencies=[Depends(verify_csrf)])

ROWS_PER_PAGE = 200
Filter = Annotated[str, Query(max_length=128)]


@router.get("")
def log_page(
    request: Request,
    researcher: ManagingResearcher,
    db: DbDep,
    action: Filter = "",
    actor: Filter = "",
    study: Filter = "",
    page: Annotated[int, Query(ge=1, le=10**6)] = 1,
) -> Response:
    """The log, newest first, narrowed by action, actor and study; whether its chain holds."""
    filters = service.Filters(action, actor, study)
    rows, total = service.log_page(db, filters, page, ROWS_PER_PAGE)
    context = {
        "researcher": researcher,
        "filters": filters,
        "choices": service.choices(db),
        "rows": rows,
        "total": total,
        "page": page,
        "pages": page_count(total, ROWS_PER_PAGE),
        "chain": service.check_chain(db),
        "query": request.url.query,
    }
    return render(request, "audit/log.html", context)


@router.get(".csv")
def log_csv(
    researcher: ManagingResearcher, db: DbDep, action: Filter = "", actor: Filter = "", study: Filter = ""
) -> Response:
    """The filtered log as a CSV, oldest first, with each row's digest."""
    rows = service.csv_rows(db, service.Filters(action, actor, study))
    return csv_download("audit-log.csv", service.CSV_FIELDS, rows)

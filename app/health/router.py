"""GET /healthz: 200 while this web process serves pages and reaches the database, else 503."""

from __future__ import annotations

import logging

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from app.health.service import database_answers

log = logging.getLogger(__name__)
router = APIRouter()


@router.get("/healthz", include_in_schema=False)
def healthz(request: Request) -> JSONResponse:
    """The load balancer's and the container's check; says nothing a stranger could use."""
    try:
        with request.app.state.sessions() as db:
            ok = database_answers(db)
    except Exception:
        log.warning("health check: the database does not answer", exc_info=True)
        ok = False
    if not ok:
        return JSONResponse({"status": "database unavailable"}, status_code=503)
    return JSONResponse({"status": "ok"}, headers={"Cache-Control": "no-store"})

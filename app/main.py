"""The web application: routers, static files, error pages and the deadline scheduler."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import AsyncIterator, Mapping
from pathlib import Path

import plotly
from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles
from sqlalchemy import Engine
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session, sessionmaker
from starlette.middleware.sessions import SessionMiddleware

from app.analysis.router import router as analysis_router
from app.audit.router import router as audit_router
from app.core.config import Settings, get_settings
from app.core.db import PROJECT_ROOT, make_engine, make_session_factory
from app.core.errors import Conflict, TooMany
from app.core.gate import DatabaseGate, gate_capacity
from app.core.guard import RequestGuard
from app.core.leader import Lease, scheduler_lease
from app.core.limits import close_limits
from app.core.security import secret_key
from app.core.templating import render, templates
from app.deps import NotSignedIn
from app.editor.router import router as editor_router
from app.evaluations.router import router as evaluations_router
from app.exports.router import router as exports_router
from app.health.router import router as health_router
from app.monitor.router import router as monitor_router
from app.participants.router import router as participants_router
from app.participation.router import router as participation_router
from app.participation.service import submit_due_sessions
from app.researchers.router import router as researchers_router
from app.runs.router import router as runs_router
from app.runs.service import fail_runs_without_workers
from app.sessions.router import router as sessions_router
from app.studies.router import router as studies_router

log = logging.getLogger(__name__)
STATIC_DIR = PROJECT_ROOT / "app" / "static"
CODEMIRROR_DIR = PROJECT_ROOT / "node_modules" / "codemirror"
PLOTLY_JS = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
COOKIE_DAYS = 60
INVALID_REQUEST = "The page sent something the server does not understand; reload the page and try again."
DATABASE_BUSY = (
    "The platform is busy for a moment; reload this page in a few seconds. Nothing you saved is lost."
)
INTERNAL = "Something went wrong on the server; the researcher has been notified. Reload the page to go on."


def create_app(
    settings: Settings | None = None, sessions: sessionmaker[Session] | None = None, scheduler: bool = True
) -> FastAPI:
    """The app on ``settings`` (the environment's by default); ``scheduler`` runs the deadline sweep."""
    settings = settings or get_settings()
    sessions = sessions or make_session_factory(
        make_engine(settings.effective_database_url, pool_size=settings.db_pool_size)
    )
    app = FastAPI(
        title="sasslab",
        lifespan=lifespan if scheduler else None,
        docs_url=None,
        redoc_url=None,
        openapi_url=None,  # the API is the pages' own, not a public one
    )
    app.state.settings = settings
    app.state.sessions = sessions
    app.state.gate = DatabaseGate(
        gate_capacity(engine_of(sessions), settings.db_pool_size), settings.db_wait_seconds
    )
    app.state.limiters = {}
    # Inside the session middleware (added after it, so outside it), which it reads the signed-in
    # participant from.
    app.add_middleware(RequestGuard, settings=settings)
    app.add_middleware(
        SessionMiddleware,
        secret_key=secret_key(settings),
        session_cookie="sasslab",
        max_age=COOKIE_DAYS * 86400,
        same_site="lax",
        https_only=settings.secure_cookies,
    )
    mount_static(app)
    routers = (
        participation_router,
        editor_router,
        runs_router,
        researchers_router,
        studies_router,
        monitor_router,
        # Before the session controls: its fixed paths (…/sessions/{n}/tags) win over {action}.
        participants_router,
        sessions_router,
        evaluations_router,
        analysis_router,
        exports_router,
        audit_router,
        health_router,
    )
    for router in routers:
        app.include_router(router)
    add_error_handlers(app)
    return app


def engine_of(sessions: sessionmaker[Session]) -> Engine:
    """The engine a session factory is bound to."""
    bind = sessions.kw["bind"]
    assert isinstance(bind, Engine), "the app's sessions are bound to one engine"
    return bind


def mount_static(app: FastAPI) -> None:
    """The platform's own files and its vendored libraries: nothing comes from a CDN."""
    if not CODEMIRROR_DIR.is_dir():
        log.error("CodeMirror is missing from %s: run `npm ci` in the project folder", CODEMIRROR_DIR)
    else:
        app.mount("/static/vendor/codemirror", StaticFiles(directory=CODEMIRROR_DIR), name="codemirror")

    @app.get("/static/vendor/plotly.min.js", include_in_schema=False)
    def plotly_js() -> FileResponse:
        return FileResponse(
            PLOTLY_JS, media_type="text/javascript", headers={"Cache-Control": "public, max-age=86400"}
        )

    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")


def add_error_handlers(app: FastAPI) -> None:
    """Plain answers for people: JSON for the page's scripts, a page for the browser."""

    @app.exception_handler(NotSignedIn)
    async def not_signed_in(request: Request, error: NotSignedIn) -> Response:
        if wants_json(request):
            return JSONResponse(
                {"detail": "You are not signed in; open your personal link again.", "redirect": error.login},
                status_code=401,
            )
        return RedirectResponse(error.login, status_code=303)

    @app.exception_handler(Conflict)
    async def conflict(request: Request, error: Conflict) -> Response:
        if wants_json(request):
            return JSONResponse({"detail": error.message, "redirect": error.redirect}, status_code=409)
        return RedirectResponse(error.redirect or "/", status_code=303)

    @app.exception_handler(TooMany)
    async def too_many(request: Request, error: TooMany) -> Response:
        retry = max(1, round(error.retry_after))
        return JSONResponse(
            {"detail": error.message, "retry_after": retry},
            status_code=429,
            headers={"Retry-After": str(retry)},
        )

    @app.exception_handler(HTTPException)
    async def http_error(request: Request, error: HTTPException) -> Response:
        return error_answer(request, error.status_code, str(error.detail), error.headers)

    @app.exception_handler(RequestValidationError)
    async def invalid_request(request: Request, error: RequestValidationError) -> Response:
        # FastAPI's own answer echoes the input back; a participant needs one plain sentence.
        return error_answer(request, 422, INVALID_REQUEST)

    @app.exception_handler(Exception)
    async def unexpected(request: Request, error: Exception) -> Response:
        # Starlette logs the error (without SQL parameters: see make_engine) after this answer.
        if isinstance(error, OperationalError):
            return error_answer(request, 503, DATABASE_BUSY, {"Retry-After": "5"})
        return error_answer(request, 500, INTERNAL)


def error_answer(
    request: Request, status: int, detail: str, headers: Mapping[str, str] | None = None
) -> Response:
    """An error as the page's script reads it (JSON) or as a page for the browser."""
    if wants_json(request):
        return JSONResponse({"detail": detail}, status_code=status, headers=headers)
    context = {"status": status, "detail": detail}
    page: Response
    if "session" not in request.scope:
        # An unexpected error is answered outside the session middleware: no CSRF token to show.
        page = templates.TemplateResponse(request, "error.html", {**context, "csrf_token": ""}, status)
    else:
        page = render(request, "error.html", context, status_code=status)
    page.headers.update(headers or {})
    return page


def wants_json(request: Request) -> bool:
    """True for the page's own API calls."""
    return request.url.path.startswith("/api/")


@contextlib.asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Run the deadline scheduler beside the app (it sweeps only while this process holds its lease)."""
    url = engine_of(app.state.sessions).url.render_as_string(hide_password=False)
    lease = app.state.scheduler_lease = scheduler_lease(url)
    task = asyncio.create_task(deadline_scheduler(app, lease))
    try:
        yield
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
        lease.release()
        close_limits(app.state)


async def deadline_scheduler(app: FastAPI, lease: Lease) -> None:
    """Submit sessions whose deadline has passed, even when nobody's browser is open; of all the
    platform's web processes, only the one holding ``lease`` sweeps, so each sweep runs once."""
    period = app.state.settings.deadline_sweep_seconds
    while True:
        try:
            if not await asyncio.to_thread(lease.hold):
                await asyncio.sleep(period)
                continue
            silent_after = app.state.settings.worker_silent_after_seconds
            done = await asyncio.to_thread(sweep_deadlines, app.state.sessions, silent_after)
            if done:
                log.info("submitted %d sessions at their deadline: %s", len(done), done)
        except Exception:
            log.exception("the deadline sweep failed; it runs again in %.0f s", period)
        await asyncio.sleep(period)


def sweep_deadlines(sessions: sessionmaker[Session], silent_after: float = 20.0) -> list[int]:
    """One pass of the scheduler, in its own transactions: sessions past their deadline are
    submitted, and with no worker left, runs nobody will start are failed with a message."""
    with sessions() as db, db.begin():
        done = submit_due_sessions(db)
    with sessions() as db, db.begin():
        failed = fail_runs_without_workers(db, silent_after)
    if failed:
        log.error("no worker is running: runs %s failed instead of waiting for one", failed)
    return done

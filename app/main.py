"""The web application: routers, static files, error pages and the deadline scheduler."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import AsyncIterator
from pathlib import Path

import plotly
from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import FileResponse, JSONResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles
from sqlalchemy.orm import Session, sessionmaker
from starlette.middleware.sessions import SessionMiddleware

from app.core.config import Settings, get_settings
from app.core.db import PROJECT_ROOT, make_engine, make_session_factory
from app.core.errors import Conflict, TooMany
from app.core.security import secret_key
from app.core.templating import render
from app.deps import NotSignedIn
from app.editor.router import router as editor_router
from app.participation.router import router as participation_router
from app.participation.service import submit_due_sessions
from app.researchers.router import router as researchers_router
from app.runs.router import router as runs_router

log = logging.getLogger(__name__)
STATIC_DIR = PROJECT_ROOT / "app" / "static"
CODEMIRROR_DIR = PROJECT_ROOT / "node_modules" / "codemirror"
PLOTLY_JS = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
COOKIE_DAYS = 60


def create_app(
    settings: Settings | None = None, sessions: sessionmaker[Session] | None = None, scheduler: bool = True
) -> FastAPI:
    """The app on ``settings`` (the environment's by default); ``scheduler`` runs the deadline sweep."""
    settings = settings or get_settings()
    sessions = sessions or make_session_factory(make_engine(settings.effective_database_url))
    app = FastAPI(title="sasslab", lifespan=lifespan if scheduler else None, docs_url=None, redoc_url=None)
    app.state.settings = settings
    app.state.sessions = sessions
    app.state.limiters = {}
    app.add_middleware(
        SessionMiddleware,
        secret_key=secret_key(settings),
        session_cookie="sasslab",
        max_age=COOKIE_DAYS * 86400,
        same_site="lax",
        https_only=settings.secure_cookies,
    )
    mount_static(app)
    for router in (participation_router, editor_router, runs_router, researchers_router):
        app.include_router(router)
    add_error_handlers(app)
    return app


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
        if wants_json(request):
            return JSONResponse(
                {"detail": error.detail}, status_code=error.status_code, headers=error.headers
            )
        return render(
            request,
            "error.html",
            {"status": error.status_code, "detail": error.detail},
            status_code=error.status_code,
        )


def wants_json(request: Request) -> bool:
    """True for the page's own API calls."""
    return request.url.path.startswith("/api/")


@contextlib.asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Run the deadline scheduler beside the app."""
    task = asyncio.create_task(deadline_scheduler(app))
    try:
        yield
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task


async def deadline_scheduler(app: FastAPI) -> None:
    """Submit sessions whose deadline has passed, even when nobody's browser is open."""
    period = app.state.settings.deadline_sweep_seconds
    while True:
        try:
            done = await asyncio.to_thread(sweep_deadlines, app.state.sessions)
            if done:
                log.info("submitted %d sessions at their deadline: %s", len(done), done)
        except Exception:
            log.exception("the deadline sweep failed; it runs again in %.0f s", period)
        await asyncio.sleep(period)


def sweep_deadlines(sessions: sessionmaker[Session]) -> list[int]:
    """One pass of the scheduler, in its own transaction."""
    with sessions() as db, db.begin():
        return submit_due_sessions(db)

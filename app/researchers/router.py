"""Researchers' sign-in and the overview of studies and participants."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request
from fastapi.responses import RedirectResponse, Response

from app.core.security import limiter, verify_csrf
from app.core.templating import render
from app.deps import CurrentResearcher, DbDep, PostedForm, SettingsDep
from app.models import Researcher
from app.researchers import service

router = APIRouter(prefix="/researcher", dependencies=[Depends(verify_csrf)])


@router.get("/login")
def login_form(request: Request) -> Response:
    """The sign-in form."""
    return render(request, "researchers/login.html", {"error": None, "username": ""})


@router.post("/login")
def login(request: Request, form: PostedForm, db: DbDep, settings: SettingsDep) -> Response:
    """Sign in (rate-limited per address against guessing)."""
    username, password = form.get("username", ""), form.get("password", "")
    address = request.client.host if request.client else "unknown"
    attempts = limiter(request, "login", settings.joins_per_minute)
    wait = attempts.blocked(address)
    researcher = None if wait is not None else service.authenticate(db, username, password)
    if researcher is None and wait is None:
        attempts.hit(address)  # only failures count
    if researcher is None:
        error = (
            f"Too many attempts; try again in {wait:.0f} s."
            if wait is not None
            else "Wrong username or password."
        )
        return render(
            request,
            "researchers/login.html",
            {"error": error, "username": username},
            status_code=429 if wait is not None else 400,
        )
    request.session.clear()
    request.session["researcher_id"] = researcher.id
    request.session["epoch"] = researcher.session_epoch
    return RedirectResponse("/researcher", status_code=303)


@router.post("/logout")
def logout(request: Request, db: DbDep) -> Response:
    """Sign out: the account's epoch moves on, so this cookie and every copy of it stop working."""
    researcher_id = request.session.get("researcher_id")
    researcher = db.get(Researcher, researcher_id) if isinstance(researcher_id, int) else None
    if researcher is not None and request.session.get("epoch", 0) == researcher.session_epoch:
        researcher.session_epoch += 1
    request.session.clear()
    return RedirectResponse("/researcher/login", status_code=303)


@router.get("")
def home(request: Request, researcher: CurrentResearcher, db: DbDep, settings: SettingsDep) -> Response:
    """Studies, their versions and who is where."""
    return render(
        request,
        "researchers/overview.html",
        {
            "researcher": researcher,
            "studies": service.overview(db),
            "base_url": settings.base_url,
            "workers": service.worker_status(db, settings.worker_silent_after_seconds),
        },
    )

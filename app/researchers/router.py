"""Researchers' sign-in and the overview of studies and participants."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request
from fastapi.responses import RedirectResponse, Response

from app.core.security import limiter, verify_csrf
from app.core.templating import render
from app.deps import CurrentResearcher, DbDep, PostedForm, SettingsDep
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
    wait = limiter(request, "login", settings.joins_per_minute).hit(address)
    researcher = None if wait is not None else service.authenticate(db, username, password)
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
    return RedirectResponse("/researcher", status_code=303)


@router.post("/logout")
def logout(request: Request) -> Response:
    """Sign out."""
    request.session.clear()
    return RedirectResponse("/researcher/login", status_code=303)


@router.get("")
def home(request: Request, researcher: CurrentResearcher, db: DbDep, settings: SettingsDep) -> Response:
    """Studies, their versions and who is where."""
    return render(
        request,
        "researchers/overview.html",
        {"researcher": researcher, "studies": service.overview(db), "base_url": settings.base_url},
    )

"""Researchers' sign-in, the overview of studies and participants, and accounts (administrators')."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Path, Request
from fastapi.responses import RedirectResponse, Response
from sqlalchemy.orm import Session

from app.core.limits import limiter
from app.core.security import verify_csrf
from app.core.templating import render
from app.deps import Administrator, CurrentResearcher, DbDep, PostedForm, SettingsDep, actor_of
from app.models import Researcher, Role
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
            "studies": service.overview(db, researcher),
            "base_url": settings.base_url,
            "workers": service.worker_status(db, settings.worker_silent_after_seconds),
        },
    )


def accounts_page(
    request: Request,
    db: Session,
    admin: Researcher,
    problem: str | None = None,
    form: dict[str, str] | None = None,
    status_code: int = 200,
) -> Response:
    """The accounts, the form for a new one, and what went wrong with the last change."""
    context = {
        "researcher": admin,
        "accounts": service.accounts(db),
        "assigned": service.assignments(db),
        "studies": service.visible_studies(db, admin),
        "roles": [role.value for role in Role],
        "problem": problem,
        "form": form or {},
        "done": request.query_params.get("done"),
    }
    return render(request, "researchers/accounts.html", context, status_code)


@router.get("/accounts")
def list_accounts(request: Request, admin: Administrator, db: DbDep) -> Response:
    """Every researcher account with its role, and the form for a new one."""
    return accounts_page(request, db, admin)


@router.post("/accounts")
def add_account(request: Request, admin: Administrator, form: PostedForm, db: DbDep) -> Response:
    """A new account with its role and first password (audited)."""
    username, role = form.get("username", ""), form.get("role", "")
    try:
        service.add_account(db, username, role, form.get("password", ""), actor_of(admin))
    except ValueError as error:
        kept = {"username": username, "role": role}
        return accounts_page(request, db, admin, str(error), kept, status_code=400)
    return RedirectResponse(f"/researcher/accounts?done={username.strip()}", status_code=303)


def found_account(db: Session, account_id: int) -> Researcher:
    """The account, or a 404."""
    account = db.get(Researcher, account_id)
    if account is None:
        raise HTTPException(404, "No such account.")
    return account


@router.post("/accounts/{account_id}/role")
def set_role(
    request: Request,
    account_id: Annotated[int, Path(ge=1, le=2**31 - 1)],
    admin: Administrator,
    form: PostedForm,
    db: DbDep,
) -> Response:
    """Give an account another role (audited, before and after; its sessions end)."""
    account = found_account(db, account_id)
    try:
        service.change_role(db, account, form.get("role", ""), actor_of(admin))
    except ValueError as error:
        return accounts_page(request, db, admin, str(error), status_code=400)
    return RedirectResponse(f"/researcher/accounts?done={account.username}", status_code=303)


@router.post("/accounts/{account_id}/studies")
def assign_studies(
    request: Request,
    account_id: Annotated[int, Path(ge=1, le=2**31 - 1)],
    admin: Administrator,
    form: PostedForm,
    db: DbDep,
) -> Response:
    """Assign an assistant the studies ticked (``study-<slug>``), audited before and after."""
    account = found_account(db, account_id)
    slugs = {key.removeprefix("study-") for key, value in form.items() if key.startswith("study-") and value}
    try:
        service.assign_studies(db, account, slugs, actor_of(admin))
    except ValueError as error:
        return accounts_page(request, db, admin, str(error), status_code=400)
    return RedirectResponse(f"/researcher/accounts?done={account.username}", status_code=303)

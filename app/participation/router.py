"""The participant's pages: joining, then wherever the server says they are (/s/<page>).

What each page shows and what submitting it does are the flow's table (flow.py).
"""

from __future__ import annotations

from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.responses import RedirectResponse, Response
from sqlalchemy.orm import Session

from app.core.errors import FormErrors
from app.core.limits import limiter
from app.core.security import code_digest, code_of_token, normalise_code, verify_csrf
from app.core.templating import render
from app.deps import CurrentGroup, CurrentParticipant, CurrentStudy, DbDep, PostedForm, SettingsDep
from app.models import Participant, StudySession
from app.participation import flow, service
from app.participation.pages import PageContext

router = APIRouter(dependencies=[Depends(verify_csrf)])


def see_other(url: str) -> RedirectResponse:
    """A redirect the browser follows with GET."""
    return RedirectResponse(url, status_code=303)


@router.get("/")
def home(request: Request) -> Response:
    """Participants go to their page; everyone else to the join form."""
    return see_other("/s/" if "participant_id" in request.session else "/join")


@router.get("/join")
def join_form(request: Request) -> Response:
    """The form for typing a participant code."""
    return render(request, "participation/join.html", {"errors": {}, "code": ""})


@router.post("/join")
def join_by_code(request: Request, form: PostedForm, db: DbDep, settings: SettingsDep) -> Response:
    """Sign in with a typed code (rate-limited per address against guessing)."""
    code = form.get("code", "")
    address = request.client.host if request.client else "unknown"
    # Only wrong codes count: a lab behind one address signs in a whole room at once.
    attempts = limiter(request, "join", settings.joins_per_minute)
    wait = attempts.blocked(address)
    if wait is not None:
        return render(
            request,
            "participation/join.html",
            {"errors": {"code": f"Too many attempts; try again in {wait:.0f} s."}, "code": code},
            status_code=429,
        )
    participant = service.by_code(db, code)
    if participant is None:
        attempts.hit(address)
        return render(
            request,
            "participation/join.html",
            {"errors": {"code": "No participant has this code; check it and try again."}, "code": code},
            status_code=400,
        )
    return sign_in(request, participant, normalise_code(code))


@router.get("/join/{token}")
def join_by_link(token: str, request: Request, db: DbDep) -> Response:
    """Sign in with a personal link."""
    participant = service.by_token(db, token)
    if participant is None:
        raise HTTPException(404, "This link is not valid. Ask the researcher for your link or code.")
    code = code_of_token(token)
    # Participants enrolled before codes were derived from links have another code: unknown here.
    return sign_in(request, participant, code if code_digest(code) == participant.code_digest else None)


def sign_in(request: Request, participant: Participant, code: str | None) -> Response:
    """Remember the participant (and their code, to show it) in this browser's signed cookie,
    replacing anyone before."""
    request.session.clear()
    request.session["participant_id"] = participant.id
    request.session["epoch"] = participant.session_epoch
    if code is not None:
        request.session["code"] = code
    return see_other("/s/")


@router.post("/signout")
def sign_out(request: Request, participant: CurrentParticipant) -> Response:
    """Sign out of this browser (a shared lab machine), and make every copy of the cookie useless."""
    participant.session_epoch += 1
    request.session.clear()
    return see_other("/join")


@router.get("/s/")
def where_am_i(participant: CurrentParticipant, study: CurrentStudy, db: DbDep) -> Response:
    """Wherever the participant is."""
    return see_other(f"/s/{service.resolve_page(db, participant, study)}")


@router.get("/s/{page}")
def show_page(
    page: str,
    request: Request,
    participant: CurrentParticipant,
    study: CurrentStudy,
    group: CurrentGroup,
    db: DbDep,
) -> Response:
    """The participant's current page; any other page redirects there."""
    current = service.resolve_page(db, participant, study)
    if page != current:
        return see_other(f"/s/{current}")
    session = session_now(db, participant)
    visit = service.enter_page(db, participant, current, session)
    context = PageContext(request, db, participant, study, group, session, visit)
    return flow.STEP[current].show(context, None, {})


@router.post("/s/{page}")
def submit_page(
    page: str,
    request: Request,
    form: PostedForm,
    participant: CurrentParticipant,
    study: CurrentStudy,
    group: CurrentGroup,
    db: DbDep,
) -> Response:
    """Submit the current page; a stale form (another tab moved on) just redirects."""
    current = service.resolve_page(db, participant, study)
    step = flow.STEP[current]
    if page != current or step.submit is None:
        return see_other(f"/s/{current}")
    session = session_now(db, participant)
    visit = service.open_visit(db, participant, current, session)
    context = PageContext(request, db, participant, study, group, session, visit)
    try:
        step.submit(context, form)
    except FormErrors as problems:
        return step.show(context, form, problems.errors)
    return see_other(f"/s/{service.leave_page(db, participant, study, session)}")


def session_now(db: Session, participant: Participant) -> StudySession:
    """The participant's session, looked up after time's moves (which may begin the next one)."""
    session = service.session_of(db, participant)
    if session is None:
        raise HTTPException(404, "This session does not exist.")
    return session

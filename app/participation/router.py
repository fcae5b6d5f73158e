"""The participant's pages: joining, then wherever the server says they are (/s/<page>)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from datetime import datetime
from typing import Any

from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.responses import RedirectResponse, Response
from markdown_it import MarkdownIt
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.errors import FormErrors
from app.core.security import limiter, verify_csrf
from app.core.templating import render
from app.deps import CurrentParticipant, DbDep, PostedForm, SettingsDep
from app.editor import service as editor
from app.models import Participant, StudySession
from app.participation import flow, service
from app.questionnaires import service as questionnaires
from app.rl.domains.registry import get_domain
from app.studies.schemas import StudyFile, tutorial_text
from app.studies.service import study_of
from app.tutorials.pictures import tutorial_pictures

router = APIRouter(dependencies=[Depends(verify_csrf)])
markdown = MarkdownIt("commonmark", {"html": False})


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
    wait = limiter(request, "join", settings.joins_per_minute).hit(address)
    if wait is not None:
        return render(
            request,
            "participation/join.html",
            {"errors": {"code": f"Too many attempts; try again in {wait:.0f} s."}, "code": code},
            status_code=429,
        )
    participant = service.by_code(db, code)
    if participant is None:
        return render(
            request,
            "participation/join.html",
            {"errors": {"code": "No participant has this code; check it and try again."}, "code": code},
            status_code=400,
        )
    return sign_in(request, participant)


@router.get("/join/{token}")
def join_by_link(token: str, request: Request, db: DbDep) -> Response:
    """Sign in with a personal link."""
    participant = service.by_token(db, token)
    if participant is None:
        raise HTTPException(404, "This link is not valid. Ask the researcher for your link or code.")
    return sign_in(request, participant)


def sign_in(request: Request, participant: Participant) -> Response:
    """Remember the participant in this browser's signed cookie (replacing anyone before)."""
    request.session.clear()
    request.session["participant_id"] = participant.id
    return see_other("/s/")


@router.get("/s/")
def where_am_i(participant: CurrentParticipant, db: DbDep) -> Response:
    """Wherever the participant is."""
    return see_other(f"/s/{resolve(db, participant)}")


def resolve(db: Session, participant: Participant) -> str:
    """The participant's page now, after the clock's moves (a passed deadline submits)."""
    page = service.resolve_page(db, participant)
    if page == "editor":
        session = service.session_of(db, participant)
        if session is not None and editor.submit_if_due(db, session, participant):
            page = participant.page
    return page


@router.get("/s/{page}")
def show_page(page: str, request: Request, participant: CurrentParticipant, db: DbDep) -> Response:
    """The participant's current page; any other page redirects there."""
    current = resolve(db, participant)
    if page != current:
        return see_other(f"/s/{current}")
    context = PageContext(request, db, participant)
    service.enter_page(db, participant, page, context.session_id(page))
    return SHOW[page](context, None, {})


@router.post("/s/{page}")
def submit_page(
    page: str, request: Request, form: PostedForm, participant: CurrentParticipant, db: DbDep
) -> Response:
    """Submit the current page; a stale form (another tab moved on) just redirects."""
    current = resolve(db, participant)
    if page != current or page not in SUBMIT:
        return see_other(f"/s/{current}")
    context = PageContext(request, db, participant)
    try:
        SUBMIT[page](context, form)
    except FormErrors as problems:
        return SHOW[page](context, form, problems.errors)
    return see_other(f"/s/{service.leave_page(db, participant, page)}")


class PageContext:
    """What a page's handlers need: the request, the database, the participant and their study."""

    def __init__(self, request: Request, db: Session, participant: Participant) -> None:
        self.request = request
        self.db = db
        self.participant = participant
        self.study: StudyFile = study_of(service.version_of(db, participant))
        self.group = self.study.group(participant.group_key)

    @property
    def session(self) -> StudySession:
        """The participant's current session."""
        session = service.session_of(self.db, self.participant)
        if session is None:
            raise HTTPException(404, "This session does not exist.")
        return session

    def session_id(self, page: str) -> int | None:
        """The session a page belongs to (None for consent and demographics)."""
        return self.session.id if page in flow.PER_SESSION else None

    def render(self, name: str, extra: dict[str, Any], status_code: int = 200) -> Response:
        """A participant page with the study's and session's basics filled in."""
        base = {
            "study_title": self.study.title,
            "participant_code": self.participant.code,
            "page": self.participant.page,
            "session_number": self.participant.session_number,
            "session_count": self.study.session_count(),
        }
        return render(self.request, name, {**base, **extra}, status_code)


Form = Mapping[str, str]
Errors = dict[str, str]


def show_consent(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The consent text and the agreement box."""
    return context.render(
        "participation/consent.html",
        {
            "consent_html": markdown.render(context.study.consent.text),
            "consent_version": context.study.consent.version,
            "errors": errors,
        },
        400 if errors else 200,
    )


def submit_consent(context: PageContext, form: Form) -> None:
    """Record the agreement."""
    service.give_consent(context.db, context.participant, context.study, form.get("agree") == "yes")


def show_demographics(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The demographic questions, with answers kept after an error."""
    return context.render(
        "participation/demographics.html",
        {
            "asked": context.study.demographics,
            "choices": service.CHOICES,
            "form": form or {},
            "errors": errors,
        },
        400 if errors else 200,
    )


def submit_demographics(context: PageContext, form: Form) -> None:
    """Store the answers."""
    service.save_demographics(context.db, context.participant, context.study, form)


def show_tutorial(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The domain and condition's tutorial, with pictures the platform draws."""
    session = context.session
    domain = get_domain(session.domain)
    return context.render(
        "participation/tutorial.html",
        {
            "tutorial_html": markdown.render(
                tutorial_text(session.domain, session.condition, context.group.tile_coding)
            ),
            "pictures": tutorial_pictures(session.domain),
            "domain_title": domain.name.title(),
            "condition": session.condition,
            "condition_title": editor.CONDITION_TITLES[session.condition],
            "time_limit_minutes": minutes(session.time_limit_seconds),
        },
    )


def minutes(seconds: int | None) -> int | None:
    """A time limit in whole minutes (None: no limit)."""
    return None if seconds is None else seconds // 60


def submit_tutorial(context: PageContext, form: Form) -> None:
    """Start the session's clock."""
    editor.start_editing(context.session)


def show_editor(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The timed editor."""
    session = context.session
    editor.start_editing(session)
    data = editor_data(context.db, session, context.study, context)
    return context.render("editor/editor.html", {"editor": data})


def editor_data(db: Session, session: StudySession, study: StudyFile, context: PageContext) -> dict[str, Any]:
    """Everything the editor page's script starts from (see the editor's API)."""
    domain = get_domain(session.domain)
    runs = editor.session_runs(db, session.id)
    finished = [editor.run_summary(db, run) for run in runs if run.status not in editor.ACTIVE]
    return {
        "session": {
            "id": session.id,
            "number": session.number,
            "of": study.session_count(),
            "domain": domain.id,
            "domain_title": domain.name.title(),
            "condition": session.condition,
            "condition_title": editor.CONDITION_TITLES[session.condition],
        },
        "source": editor.current_source(db, session, context.group),
        "seq": session.last_seq,
        "deadline": iso(session.deadline_at),
        "server_now": iso(utcnow()),
        "paused": session.paused_at is not None,
        "lower_is_better": domain.lower_is_better,
        "score_label": domain.score_name,
        "baseline": editor.baseline_curve(domain.id, study.procedures.test),
        "runs": finished,
        "active_run": editor.active_run_id(db, session.id),
        "max_code_bytes": context.request.app.state.settings.code_max_bytes,
        "urls": {
            "save": "/api/editor/save",
            "check": "/api/editor/check",
            "run": "/api/editor/run",
            "submit": "/api/editor/submit",
            "state": "/api/editor/state",
            "events": "/api/runs/{id}/events",
            "cancel": "/api/runs/{id}/cancel",
            "replay": "/api/runs/{id}/replay",
        },
    }


def iso(moment: datetime | None) -> str | None:
    """An instant for the page's script, in UTC."""
    return None if moment is None else moment.isoformat().replace("+00:00", "Z")


def show_tlx(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """NASA-TLX for the session just submitted."""
    data = questionnaires.tlx_context(context.session.id, context.study.tlx.weights, form, errors)
    return context.render("questionnaires/tlx.html", data, 400 if errors else 200)


def submit_tlx(context: PageContext, form: Form) -> None:
    """Store the TLX answers."""
    event = service.open_visit(context.db, context.participant.id, "tlx", context.session.id)
    questionnaires.save_tlx(
        context.db, context.session.id, form, context.study.tlx.weights, event.entered_at if event else None
    )


def show_likert(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The study's Likert items."""
    data = questionnaires.likert_context(context.study.likert.items, form, errors)
    return context.render("questionnaires/likert.html", data, 400 if errors else 200)


def submit_likert(context: PageContext, form: Form) -> None:
    """Store the Likert answers."""
    questionnaires.save_likert(
        context.db, context.session.id, context.study.likert.items, context.study.likert.version, form
    )


def show_wait(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """When the next session opens."""
    session = context.session
    return context.render(
        "participation/wait.html",
        {"opens_at": iso(session.opens_at), "next_number": session.number, "first": session.number == 1},
    )


def show_done(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """The end of the study."""
    return context.render("participation/done.html", {})


def show_withdrawn(context: PageContext, form: Form | None, errors: Errors) -> Response:
    """A withdrawn participant's page."""
    return context.render("participation/withdrawn.html", {})


Show = Callable[[PageContext, Form | None, Errors], Response]
SHOW: dict[str, Show] = {
    "consent": show_consent,
    "demographics": show_demographics,
    "tutorial": show_tutorial,
    "editor": show_editor,
    "tlx": show_tlx,
    "likert": show_likert,
    "wait": show_wait,
    "done": show_done,
    "withdrawn": show_withdrawn,
}
SUBMIT: dict[str, Callable[[PageContext, Form], None]] = {
    "consent": submit_consent,
    "demographics": submit_demographics,
    "tutorial": submit_tutorial,
    "tlx": submit_tlx,
    "likert": submit_likert,
}

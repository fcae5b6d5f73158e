"""The live monitor of a study's participants, and a participant's page for researchers: their
sessions, clocks, runs and answers, and the session controls (pause, resume, extend, submit
now), each audited with its reason."""

from __future__ import annotations

import math
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Path, Query, Request
from fastapi.responses import RedirectResponse, Response
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.errors import Conflict
from app.core.listings import page_count
from app.core.security import verify_csrf
from app.core.templating import render
from app.core.timestamps import iso_utc
from app.deps import DbDep, ManagingResearcher, PostedForm, SettingsDep, actor_of
from app.editor.service import run_curve
from app.models import Participant, Researcher, Study
from app.monitor import service
from app.participation.service import exclude, participant_in_study, session_of

router = APIRouter(prefix="/researcher/studies/{slug}", dependencies=[Depends(verify_csrf)])

RowId = Annotated[int, Path(ge=1, le=2**31 - 1)]
DONE = {
    "pause": "Session {number}'s clock is paused.",
    "resume": "Session {number}'s clock runs again.",
    "extend": "Session {number} has more time.",
    "submit": "Session {number} is submitted: the participant goes on to what follows it.",
    "exclude": "The participant is excluded from the analysis; their study goes on as before.",
}


def done_message(done: str) -> str | None:
    """What the last control did, from the ``done=action-number`` the redirect carries."""
    action, _, number = done.partition("-")
    if action not in DONE or not (number.isascii() and number.isdigit()):
        return None
    return DONE[action].format(number=int(number))


def found_participant(db: Session, slug: str, number: int) -> Participant:
    """The study's participant, or a 404 naming what was looked for."""
    participant = participant_in_study(db, slug, number)
    if participant is None:
        raise HTTPException(404, f"The study {slug!r} has no participant P{number:04d}.")
    return participant


def participant_page(
    request: Request,
    db: Session,
    researcher: Researcher,
    slug: str,
    participant: Participant,
    problem: str | None = None,
    status_code: int = 200,
) -> Response:
    """The participant's page, with what went wrong with the last control, if anything."""
    context = {
        "researcher": researcher,
        "slug": slug,
        "view": service.participant_view(db, participant),
        "done": done_message(request.query_params.get("done", "")),
        "problem": problem,
    }
    return render(request, "monitor/participant.html", context, status_code)


@router.get("/participants/{number}")
def show_participant(
    request: Request, slug: str, number: RowId, researcher: ManagingResearcher, db: DbDep
) -> Response:
    """Who the participant is, where they are, and each session's clock, runs and answers."""
    return participant_page(request, db, researcher, slug, found_participant(db, slug, number))


@router.get("/participants/{number}/sessions/{session_number}/history")
def session_history(
    request: Request,
    slug: str,
    number: RowId,
    session_number: Annotated[int, Path(ge=1, le=1000)],
    researcher: ManagingResearcher,
    db: DbDep,
    old: Annotated[int | None, Query(alias="from", ge=1, le=2**31 - 1)] = None,
    new: Annotated[int | None, Query(alias="to", ge=1, le=2**31 - 1)] = None,
) -> Response:
    """The session's editing history: every saved version, two compared, step by step."""
    participant = found_participant(db, slug, number)
    session = session_of(db, participant, session_number)
    if session is None:
        raise HTTPException(404, f"P{number:04d} has no session {session_number}.")
    try:
        found = service.history(db, session, old, new)
    except ValueError as error:
        raise HTTPException(404, str(error)) from None
    context = {
        "researcher": researcher,
        "slug": slug,
        "participant": participant,
        "session": session,
        "history": found,
    }
    return render(request, "monitor/history.html", context)


@router.get("/participants/{number}/runs/{run_id}")
def show_run(
    request: Request,
    slug: str,
    number: RowId,
    run_id: RowId,
    researcher: ManagingResearcher,
    db: DbDep,
) -> Response:
    """One test run: its code (the error's line marked), its curve, its scores and how it ended."""
    participant = found_participant(db, slug, number)
    run = service.run_of(db, participant, run_id)
    if run is None:
        raise HTTPException(404, f"P{number:04d} has no run #{run_id}.")
    context = {
        "researcher": researcher,
        "slug": slug,
        "participant": participant,
        "run": run,
        "lines": (run.source or "").splitlines(),
        "curve": run_curve(db, run.id),
    }
    return render(request, "monitor/run.html", context)


@router.post("/participants/{number}/exclude")
def exclude_participant(
    request: Request, slug: str, number: RowId, researcher: ManagingResearcher, form: PostedForm, db: DbDep
) -> Response:
    """Exclude the participant from the analysis, with the reason (audited); the study goes on."""
    participant = found_participant(db, slug, number)
    try:
        exclude(db, participant, actor_of(researcher), form.get("reason", ""))
    except ValueError as error:
        return participant_page(request, db, researcher, slug, participant, str(error), 400)
    return RedirectResponse(f"/researcher/studies/{slug}/participants/{number}?done=exclude-0", 303)


@router.post("/participants/{number}/sessions/{session_number}/{action}")
def control_session(
    request: Request,
    slug: str,
    number: RowId,
    session_number: Annotated[int, Path(ge=1, le=1000)],
    action: str,
    researcher: ManagingResearcher,
    form: PostedForm,
    db: DbDep,
) -> Response:
    """Pause, resume, extend (by ``minutes``) or submit the session now, with ``reason``."""
    if action not in service.ACTIONS:
        raise HTTPException(404, f"No session control {action!r}; one of {', '.join(service.ACTIONS)}.")
    participant = found_participant(db, slug, number)
    session = session_of(db, participant, session_number)
    if session is None:
        raise HTTPException(404, f"P{number:04d} has no session {session_number}.")
    try:
        minutes = parse_minutes(form.get("minutes", "")) if action == "extend" else 0.0
        service.change_session(
            db, participant, session, action, actor_of(researcher), form.get("reason", ""), minutes
        )
    except ValueError as error:
        return participant_page(request, db, researcher, slug, participant, str(error), 400)
    except Conflict as error:
        return participant_page(request, db, researcher, slug, participant, error.message, 409)
    url = f"/researcher/studies/{slug}/participants/{number}?done={action}-{session_number}"
    return RedirectResponse(url, status_code=303)


def parse_minutes(text: str) -> float:
    """The minutes of an extension, or ValueError saying what is allowed."""
    try:
        minutes = float(text)
    except ValueError:
        raise ValueError("Extend by a number of minutes (up to 600).") from None
    if not math.isfinite(minutes):
        raise ValueError("Extend by a number of minutes (up to 600).")
    return minutes


MONITOR_ROWS = 100
"""Participants on one page of the monitor."""


def monitor_data(
    slug: str,
    researcher: ManagingResearcher,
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
def monitor(request: Request, slug: str, researcher: ManagingResearcher, data: MonitorData) -> Response:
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

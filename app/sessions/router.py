"""The session controls over HTTP: pause, resume, extend, submit now and reopen, each with a reason."""

from __future__ import annotations

import math
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Path, Request
from fastapi.responses import Response

from app.core.errors import Conflict
from app.core.security import verify_csrf
from app.deps import DbDep, PostedForm, StudyStaff, actor_of
from app.participants.router import done, found_participant, participant_page
from app.participation.service import session_of
from app.sessions import service

router = APIRouter(prefix="/researcher/studies/{slug}/participants", dependencies=[Depends(verify_csrf)])


@router.post("/{number}/sessions/{session_number}/{action}")
def control_session(
    request: Request,
    slug: str,
    number: Annotated[int, Path(ge=1, le=2**31 - 1)],
    session_number: Annotated[int, Path(ge=1, le=1000)],
    action: str,
    researcher: StudyStaff,
    form: PostedForm,
    db: DbDep,
) -> Response:
    """Apply ``action`` to the session with ``reason`` (and ``minutes`` to extend or reopen)."""
    if action not in service.ACTIONS:
        raise HTTPException(404, f"No session control {action!r}; one of {', '.join(service.ACTIONS)}.")
    participant = found_participant(db, slug, number)
    session = session_of(db, participant, session_number)
    if session is None:
        raise HTTPException(404, f"P{number:04d} has no session {session_number}.")
    try:
        minutes = parse_minutes(form.get("minutes", "")) if action in ("extend", "reopen") else 0.0
        service.change_session(
            db, participant, session, action, actor_of(researcher), form.get("reason", ""), minutes
        )
    except ValueError as error:
        return participant_page(request, db, researcher, slug, participant, str(error), 400)
    except Conflict as error:
        return participant_page(request, db, researcher, slug, participant, error.message, 409)
    return done(slug, number, action, session_number)


def parse_minutes(text: str) -> float:
    """The minutes of an extension or a reopened clock, or ValueError saying what is allowed."""
    rule = f"Give a number of minutes (up to {service.MAX_MINUTES})."
    try:
        minutes = float(text)
    except ValueError:
        raise ValueError(rule) from None
    if not math.isfinite(minutes):
        raise ValueError(rule)
    return minutes

"""The editor page's API: autosave, static check, starting a test run, the clock, submit.

The runs themselves (cancel, replay, the live curve) are app/runs' API.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, TypeVar

from fastapi import APIRouter, Depends, HTTPException, Request
from pydantic import BaseModel, ValidationError
from sqlalchemy.orm import Session

from app.core.config import Settings
from app.core.db import utcnow
from app.core.errors import Conflict, TooMany
from app.core.limits import limiter
from app.core.security import verify_csrf
from app.core.timestamps import iso_utc
from app.deps import CurrentGroup, CurrentParticipant, CurrentSession, CurrentStudy, DbDep, SettingsDep
from app.editor import service
from app.editor.schemas import CodeIn, SourceIn
from app.models import Page, Participant, SessionStatus, SnapshotReason, StudySession
from app.participation.service import submit_if_due, submit_session
from app.studies.schemas import StudyFile

router = APIRouter(prefix="/api", dependencies=[Depends(verify_csrf)])
NOT_UNDERSTOOD = (
    "The page sent something the server does not understand; reload the page (your code is saved)."
)
M = TypeVar("M", bound=BaseModel)


async def read_json(request: Request, model: type[M], settings: Settings) -> M:
    """The request's JSON body as ``model``; 413 past the code cap, read no further than that."""
    cap = settings.code_max_bytes * 2 + 4096  # JSON escapes may double the code's size
    body = bytearray()
    async for chunk in request.stream():
        body += chunk
        if len(body) > cap:
            raise HTTPException(
                413,
                f"Your code is over the limit of {settings.code_max_bytes:,} bytes. "
                "Remove something (large tables or data) and try again.",
            )
    try:
        return model.model_validate(json.loads(body or b"{}"))
    except ValidationError as error:
        raise HTTPException(422, invalid_body_message(error)) from None
    except (ValueError, RecursionError):  # not JSON, or nested deeper than the parser goes
        raise HTTPException(422, NOT_UNDERSTOOD) from None


def invalid_body_message(error: ValidationError) -> str:
    """A plain sentence for a body the models refuse (the code's NUL is named)."""
    if any("NUL" in str(problem.get("msg", "")) for problem in error.errors()):
        return "Your code holds a NUL character (\\0), which cannot be saved; remove it and try again."
    return NOT_UNDERSTOOD


async def code_body(request: Request, settings: SettingsDep) -> CodeIn:
    """The posted code and its sequence number."""
    return await read_json(request, CodeIn, settings)


async def source_body(request: Request, settings: SettingsDep) -> SourceIn:
    """The posted code."""
    return await read_json(request, SourceIn, settings)


# The body is read on the event loop by these dependencies, so that the endpoints can be plain
# functions, which FastAPI runs in its thread pool. An async endpoint would run its database
# work on the event loop: waiting there for SQLite's write lock (held by another request whose
# commit is queued behind the loop) stalls the whole server for the busy timeout.
CodeBody = Annotated[CodeIn, Depends(code_body)]
SourceBody = Annotated[SourceIn, Depends(source_body)]


def editing_session(
    db: Session, participant: Participant, study: StudyFile, session: StudySession
) -> StudySession:
    """The participant's session, which must be the one in the editor (submitted if its deadline
    passed, so that code arriving too late is refused)."""
    if participant.page != Page.EDITOR:
        raise Conflict("This session is no longer in the editor.", f"/s/{participant.page}")
    submit_if_due(db, participant, study, session)
    return session


def size_checked(source: str, settings: Settings) -> str:
    """The source, or 413 with the limit."""
    try:
        service.check_size(source, settings)
    except ValueError as error:
        raise HTTPException(413, str(error)) from None
    return source


@router.post("/editor/save")
def save(
    request: Request,
    participant: CurrentParticipant,
    study: CurrentStudy,
    current: CurrentSession,
    body: CodeBody,
    db: DbDep,
    settings: SettingsDep,
) -> dict[str, Any]:
    """Autosave: store the code if it changed (an older save arriving late is ignored)."""
    wait = limiter(request, "save", settings.saves_per_minute).hit(f"participant:{participant.id}")
    if wait is not None:
        raise HTTPException(429, f"Saving too often; the next save is in {wait:.0f} s.")
    session = editing_session(db, participant, study, current)
    saved = service.save_code(
        db, session, size_checked(body.source, settings), body.seq, SnapshotReason.AUTOSAVE, settings
    )
    # The truth about this save: ``kept`` False means the server's current code is another
    # (a later save, or another tab's at the same number), whose hash and time these are.
    snapshot = saved.snapshot
    return {
        "kept": saved.kept,
        "seq": session.last_seq,
        "saved_at": iso_utc(snapshot.saved_at if snapshot else utcnow()),
        "sha256": snapshot.sha256 if snapshot else None,
    }


@router.post("/editor/check")
def check(
    request: Request,
    participant: CurrentParticipant,
    study: CurrentStudy,
    group: CurrentGroup,
    current: CurrentSession,
    body: SourceBody,
    db: DbDep,
    settings: SettingsDep,
) -> dict[str, Any]:
    """The static check only: syntax, the function, its parameters (rate-limited: it parses)."""
    wait = limiter(request, "check", settings.checks_per_minute).hit(f"participant:{participant.id}")
    if wait is not None:
        raise TooMany(f"Checking too often; the next check is in {wait:.0f} s.", wait)
    session = editing_session(db, participant, study, current)
    error = service.static_check(size_checked(body.source, settings), session.condition, group.tile_coding)
    return {"ok": error is None, "error": error.as_dict() if error else None}


@router.post("/editor/run")
def run(
    participant: CurrentParticipant,
    study: CurrentStudy,
    group: CurrentGroup,
    current: CurrentSession,
    body: CodeBody,
    db: DbDep,
    settings: SettingsDep,
) -> dict[str, Any]:
    """Save, check, then queue a sandboxed test run; a static error comes back without a run."""
    session = editing_session(db, participant, study, current)
    outcome = service.start_run(
        db, session, study, group, size_checked(body.source, settings), body.seq, settings
    )
    if isinstance(outcome, service.StaticError):
        return {"run_id": None, "error": outcome.as_dict()}
    return {"run_id": outcome.id, "error": None}


@router.get("/editor/state")
def state(
    participant: CurrentParticipant, study: CurrentStudy, session: CurrentSession, db: DbDep
) -> dict[str, Any]:
    """The clock as the server sees it, to keep the page's countdown honest."""
    if participant.page == Page.EDITOR:
        submit_if_due(db, participant, study, session)
    moved = participant.page != Page.EDITOR
    return {
        "deadline": iso_utc(session.deadline_at),
        "server_now": iso_utc(utcnow()),
        "paused": session.paused_at is not None,
        "status": session.status,
        "remaining_seconds": service.remaining_seconds(session),
        "redirect": f"/s/{participant.page}" if moved else None,
    }


@router.post("/editor/submit")
def submit(
    participant: CurrentParticipant,
    study: CurrentStudy,
    current: CurrentSession,
    body: CodeBody,
    db: DbDep,
    settings: SettingsDep,
) -> dict[str, Any]:
    """Save the final code and submit it; then wherever the flow goes next."""
    session = editing_session(db, participant, study, current)
    if session.status == SessionStatus.EDITING:
        service.save_code(
            db, session, size_checked(body.source, settings), body.seq, SnapshotReason.SUBMIT, settings
        )
        submit_session(db, participant, study, session, automatic=False)
    return {"redirect": f"/s/{participant.page}"}

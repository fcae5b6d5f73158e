"""The editor page's API: autosave, static check, test runs with their live curve, replay, submit."""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Annotated, Any, TypeVar

from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.responses import StreamingResponse
from pydantic import BaseModel, ValidationError
from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.core.config import Settings
from app.core.db import utcnow
from app.core.errors import Conflict
from app.core.security import limiter, verify_csrf
from app.deps import CurrentParticipant, DbDep, SettingsDep
from app.editor import service
from app.editor.schemas import CodeIn, SourceIn
from app.models import Participant, Run, RunBatch, RunStatus, SnapshotReason, StudySession
from app.participation import service as participation
from app.runs.service import FINISHED, request_cancel
from app.studies.service import study_of

router = APIRouter(prefix="/api", dependencies=[Depends(verify_csrf)])
POLL_SECONDS = 0.25
"""How often a live curve looks for new points (the worker stores each as it arrives)."""
QUEUED_POLL_SECONDS = 1.0
"""How often it looks while the run waits for a worker: no points come before it starts, and in
a full room most of the open curves are waiting."""
KEEPALIVE_SECONDS = 15.0
BATCHES_PER_POLL = 500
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
    except (ValueError, ValidationError):
        raise HTTPException(
            422,
            "The page sent something the server does not understand; reload the page (your code is saved).",
        ) from None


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


def editing_session(db: Session, participant: Participant) -> StudySession:
    """The participant's session, which must be the one in the editor."""
    session = participation.session_of(db, participant)
    if session is None or participant.page != "editor":
        raise Conflict("This session is no longer in the editor.", f"/s/{participant.page}")
    service.submit_if_due(db, session, participant)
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
    request: Request, participant: CurrentParticipant, body: CodeBody, db: DbDep, settings: SettingsDep
) -> dict[str, Any]:
    """Autosave: store the code if it changed (an older save arriving late is ignored)."""
    wait = limiter(request, "save", settings.saves_per_minute).hit(f"participant:{participant.id}")
    if wait is not None:
        raise HTTPException(429, f"Saving too often; the next save is in {wait:.0f} s.")
    session = editing_session(db, participant)
    snapshot = service.save_code(
        db, session, size_checked(body.source, settings), body.seq, SnapshotReason.AUTOSAVE, settings
    )
    saved = snapshot.saved_at if snapshot else utcnow()
    return {
        "seq": session.last_seq,
        "saved_at": saved.isoformat().replace("+00:00", "Z"),
        "sha256": service.sha256(body.source),
    }


@router.post("/editor/check")
def check(
    participant: CurrentParticipant, body: SourceBody, db: DbDep, settings: SettingsDep
) -> dict[str, Any]:
    """The static check only: syntax, the function, its parameters."""
    session = editing_session(db, participant)
    group = study_of(participation.version_of(db, participant)).group(participant.group_key)
    error = service.static_check(size_checked(body.source, settings), session.condition, group.tile_coding)
    return {"ok": error is None, "error": error.as_dict() if error else None}


@router.post("/editor/run")
def run(participant: CurrentParticipant, body: CodeBody, db: DbDep, settings: SettingsDep) -> dict[str, Any]:
    """Save, check, then queue a sandboxed test run; a static error comes back without a run."""
    session = editing_session(db, participant)
    study = study_of(participation.version_of(db, participant))
    outcome = service.start_run(
        db,
        session,
        study,
        study.group(participant.group_key),
        size_checked(body.source, settings),
        body.seq,
        settings,
    )
    if isinstance(outcome, service.StaticError):
        return {"run_id": None, "error": outcome.as_dict()}
    return {"run_id": outcome.id, "error": None}


@router.get("/editor/state")
def state(participant: CurrentParticipant, db: DbDep) -> dict[str, Any]:
    """The clock as the server sees it, to keep the page's countdown honest."""
    session = participation.session_of(db, participant)
    if session is None:
        raise HTTPException(404, "No session.")
    if participant.page == "editor":
        service.submit_if_due(db, session, participant)
    moved = participant.page != "editor"
    return {
        "deadline": iso(session.deadline_at),
        "server_now": iso(utcnow()),
        "paused": session.paused_at is not None,
        "status": session.status,
        "remaining_seconds": service.remaining_seconds(session),
        "redirect": f"/s/{participant.page}" if moved else None,
    }


@router.post("/editor/submit")
def submit(
    participant: CurrentParticipant, body: CodeBody, db: DbDep, settings: SettingsDep
) -> dict[str, Any]:
    """Save the final code and submit it; then the questionnaires."""
    session = editing_session(db, participant)
    if session.status == "editing":
        service.save_code(
            db, session, size_checked(body.source, settings), body.seq, SnapshotReason.SUBMIT, settings
        )
        service.submit(db, session, participant, automatic=False)
    return {"redirect": f"/s/{participant.page}"}


def owned_run(db: Session, participant: Participant, run_id: int) -> Run:
    """The run, if it belongs to one of this participant's sessions; 404 otherwise (others' runs
    are indistinguishable from missing ones)."""
    run = db.scalar(
        select(Run)
        .join(StudySession, Run.session_id == StudySession.id)
        .where(Run.id == run_id, StudySession.participant_id == participant.id)
    )
    if run is None:
        raise HTTPException(404, "No such run.")
    return run


@router.post("/runs/{run_id}/cancel")
def cancel(run_id: int, participant: CurrentParticipant, db: DbDep) -> dict[str, str]:
    """Ask the worker to stop the run."""
    run = owned_run(db, participant, run_id)
    if run.status in FINISHED:
        return {"status": run.status}
    request_cancel(db, run.id)
    return {"status": "cancelling"}


@router.get("/runs/{run_id}/replay")
def replay(run_id: int, participant: CurrentParticipant, db: DbDep) -> dict[str, Any]:
    """The test game the run's trained agent played, frame by frame."""
    run = owned_run(db, participant, run_id)
    game = (run.result or {}).get("replay")
    if not game:
        raise HTTPException(404, "This run has no game to watch (only a finished run has one).")
    return dict(game)


@router.get("/runs/{run_id}/events")
def events(run_id: int, request: Request, participant: CurrentParticipant, db: DbDep) -> StreamingResponse:
    """The run's points as server-sent events, then its end; resumes after Last-Event-ID."""
    owned_run(db, participant, run_id)
    after = last_event_id(request)
    stream = run_events(request, request.app.state.sessions, run_id, after)
    return StreamingResponse(
        stream,
        media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )


def last_event_id(request: Request) -> int:
    """The id of the last point the browser has (0 for none)."""
    value = request.headers.get("last-event-id", "0")
    return int(value) if value.isdigit() else 0


async def run_events(
    request: Request, sessions: sessionmaker[Session], run_id: int, after: int
) -> AsyncIterator[str]:
    """Poll the stored points and the run's status; send what is new."""
    status = None
    idle = 0.0
    while not await request.is_disconnected():
        batches, run = await asyncio.to_thread(read_progress, sessions, run_id, after)
        for batch in batches:
            after = batch["id"]
            yield sse("batch", batch, after)
        if run["status"] != status:
            status = run["status"]
            yield sse("status", {"status": status})
        if status in FINISHED and len(batches) < BATCHES_PER_POLL:
            yield sse("end", run)
            return
        pause = QUEUED_POLL_SECONDS if status == RunStatus.QUEUED else POLL_SECONDS
        idle = 0.0 if batches else idle + pause
        if idle >= KEEPALIVE_SECONDS:
            idle = 0.0
            yield ": keep-alive\n\n"
        await asyncio.sleep(pause)


def read_progress(
    sessions: sessionmaker[Session], run_id: int, after: int
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Points stored after ``after``, and the run's status (with its outcome once finished).

    The status is read first: a run seen finished had stored all its points before, so the
    points read next include the last one.
    """
    with sessions() as db:
        # Every open live curve polls four times a second: only the status column and the
        # points' own columns, not the run's code, request and result, which only the end needs.
        status = db.execute(select(Run.status).where(Run.id == run_id)).scalar_one()
        rows = db.execute(
            select(RunBatch.id, RunBatch.repetition, RunBatch.index, RunBatch.games, RunBatch.score)
            .where(RunBatch.run_id == run_id, RunBatch.id > after)
            .order_by(RunBatch.id)
            .limit(BATCHES_PER_POLL)
        ).all()
        batches = [row._asdict() for row in rows]
        if status not in FINISHED:
            return batches, {"status": status}
        run = db.get_one(Run, run_id)
        return batches, {
            "status": run.status,
            "average": run.average,
            "asymptotic": run.asymptotic,
            "error": service.run_error(run),
            "replay": service.has_replay(run),
        }


def sse(event: str, data: dict[str, Any], event_id: int | None = None) -> str:
    """One server-sent event."""
    head = f"id: {event_id}\n" if event_id is not None else ""
    return f"{head}event: {event}\ndata: {json.dumps(data)}\n\n"


def iso(moment: Any) -> str | None:
    """An instant for the page's script, in UTC."""
    return None if moment is None else moment.isoformat().replace("+00:00", "Z")

"""A participant's test runs over HTTP: cancel, the replay of the trained agent, the live curve's events."""

from __future__ import annotations

import asyncio
import json
import re
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import APIRouter, Depends, HTTPException, Path, Request
from fastapi.responses import StreamingResponse
from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.core.gate import DatabaseGate
from app.core.security import verify_csrf
from app.deps import CurrentParticipant, DbDep
from app.models import Participant, Run, RunBatch, RunStatus, StudySession
from app.models.base import INT4_MAX
from app.runs.service import FINISHED, request_cancel

router = APIRouter(prefix="/api/runs", dependencies=[Depends(verify_csrf)])
POLL_SECONDS = 0.25
"""How often a live curve looks for new points (the worker stores each as it arrives)."""
QUEUED_POLL_SECONDS = 1.0
"""How often it looks while the run waits for a worker: no points come before it starts, and in
a full room most of the open curves are waiting."""
KEEPALIVE_SECONDS = 15.0
BATCHES_PER_POLL = 500
EVENT_ID = re.compile(r"[0-9]{1,18}")
"""A point's id as the stream sent it: ASCII digits within 64 bits (str.isdigit takes "²" too)."""
RunId = Annotated[int, Path(ge=1, le=INT4_MAX, description="a run's id")]
"""Run ids are 32-bit on PostgreSQL; a larger one is a 422, never a database error."""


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


@router.post("/{run_id}/cancel")
def cancel(run_id: RunId, participant: CurrentParticipant, db: DbDep) -> dict[str, str]:
    """Ask the worker to stop the run."""
    run = owned_run(db, participant, run_id)
    if run.status in FINISHED:
        return {"status": run.status}
    request_cancel(db, run.id)
    return {"status": "cancelling"}


@router.get("/{run_id}/replay")
def replay(run_id: RunId, participant: CurrentParticipant, db: DbDep) -> dict[str, Any]:
    """The test game the run's trained agent played, frame by frame."""
    run = owned_run(db, participant, run_id)
    game = (run.result or {}).get("replay")
    if not game:
        raise HTTPException(404, "This run has no game to watch (only a finished run has one).")
    return dict(game)


@router.get("/{run_id}/events")
def events(run_id: RunId, request: Request, participant: CurrentParticipant, db: DbDep) -> StreamingResponse:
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
    """The id of the last point the browser has (0 for none, or for anything but a plain number:
    the stream then starts over, which only repeats points the page draws once)."""
    value = request.headers.get("last-event-id", "0")
    return int(value) if EVENT_ID.fullmatch(value) else 0


async def run_events(
    request: Request, sessions: sessionmaker[Session], run_id: int, after: int
) -> AsyncIterator[str]:
    """Poll the stored points and the run's status; send what is new."""
    status = None
    idle = 0.0
    gate: DatabaseGate = request.app.state.gate
    while not await request.is_disconnected():
        try:
            async with gate.slot():
                batches, run = await asyncio.to_thread(read_progress, sessions, run_id, after)
        except HTTPException:  # every connection busy for a while: look again at the next poll
            await asyncio.sleep(POLL_SECONDS)
            continue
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
            "error": run.participant_error(),
            "replay": run.has_replay,
        }


def sse(event: str, data: dict[str, Any], event_id: int | None = None) -> str:
    """One server-sent event."""
    head = f"id: {event_id}\n" if event_id is not None else ""
    return f"{head}event: {event}\ndata: {json.dumps(data)}\n\n"

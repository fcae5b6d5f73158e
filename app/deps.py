"""Request dependencies: the database session (committed at the edge), who is asking, and the
signed-in participant's study, group and current session, which every feature's pages look up."""

from __future__ import annotations

from collections.abc import AsyncIterator
from typing import Annotated

import anyio
from fastapi import Depends, HTTPException, Request
from fastapi.concurrency import run_in_threadpool
from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.core.config import Settings
from app.core.gate import DatabaseGate
from app.jobs import QueueUnavailable
from app.models import Participant, Researcher, Role, Study, StudyAssistant, StudySession, StudyVersion
from app.participation.service import session_of
from app.runs.service import RUN_TASK, fail_unsent_runs
from app.studies.schemas import Group, StudyFile
from app.studies.service import study_of

NOT_QUEUED_MESSAGE = "The run could not be queued; try again in a moment (your code is saved)."


class NotSignedIn(Exception):
    """The request needs a participant (or researcher) the browser has not signed in as."""

    def __init__(self, login: str) -> None:
        super().__init__(login)
        self.login = login


async def get_db(request: Request) -> AsyncIterator[Session]:
    """A database session for the request, committed when the endpoint returns without error.

    It holds one of the gate's slots from before the first thread-pool hop until after the
    commit (app/core/gate.py), and does its own I/O in the thread pool, never on the event loop.
    """
    gate: DatabaseGate = request.app.state.gate
    async with gate.slot():
        db: Session = request.app.state.sessions()
        try:
            yield db
            await run_in_threadpool(commit, db, request.app.state.sessions)
        finally:
            # Closing rolls back whatever was not committed (an error, a cancelled request).
            with anyio.CancelScope(shield=True):
                await run_in_threadpool(db.close)


def commit(db: Session, sessions: sessionmaker[Session]) -> None:
    """Commit; if the broker refused the jobs the transaction made, end their runs (in a session
    of their own: ``db`` is spent) and say so."""
    try:
        db.commit()
    except QueueUnavailable as refused:
        run_ids = [job.kwargs["run_id"] for job in refused.jobs if job.name == RUN_TASK]
        with sessions() as cleanup, cleanup.begin():
            fail_unsent_runs(cleanup, run_ids)
        raise HTTPException(503, NOT_QUEUED_MESSAGE, headers={"Retry-After": "5"}) from None


# scope="function": the commit happens before the response is sent, so the browser's next
# request always sees what this one wrote.
DbDep = Annotated[Session, Depends(get_db, scope="function")]


def get_settings_dep(request: Request) -> Settings:
    """The app's settings."""
    settings: Settings = request.app.state.settings
    return settings


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]


def current_participant(request: Request, db: DbDep) -> Participant:
    """The participant this browser signed in as, by link or code."""
    participant_id = request.session.get("participant_id")
    participant = db.get(Participant, participant_id) if isinstance(participant_id, int) else None
    if participant is None or request.session.get("epoch", 0) != participant.session_epoch:
        raise NotSignedIn("/join")
    return participant


def current_researcher(request: Request, db: DbDep) -> Researcher:
    """The researcher signed in on this browser."""
    researcher_id = request.session.get("researcher_id")
    researcher = db.get(Researcher, researcher_id) if isinstance(researcher_id, int) else None
    if researcher is None or request.session.get("epoch", 0) != researcher.session_epoch:
        raise NotSignedIn("/researcher/login")
    return researcher


async def posted_form(request: Request) -> dict[str, str]:
    """The posted form's text fields, read on the event loop (uploads are ignored).

    Endpoints take the form through this dependency so that they can be plain functions,
    which FastAPI runs in its thread pool: an async endpoint would do its database work on
    the event loop, where waiting for SQLite's write lock stalls every other request.
    """
    form = await request.form()
    fields = {key: value for key, value in form.items() if isinstance(value, str)}
    if any("\x00" in text for field in fields.items() for text in field):
        # PostgreSQL refuses NUL in text, and no page's form can send one.
        raise HTTPException(400, "The form holds a character that cannot be stored (NUL); remove it.")
    return fields


PostedForm = Annotated[dict[str, str], Depends(posted_form)]
CurrentParticipant = Annotated[Participant, Depends(current_participant)]
CurrentResearcher = Annotated[Researcher, Depends(current_researcher)]

MANAGING_ROLES = (Role.ADMINISTRATOR, Role.RESEARCHER)
NOT_FOR_ASSISTANTS = (
    "This page is for researchers and administrators: studies, participants' codes and links, "
    "their sessions and their code."
)


def managing_researcher(researcher: CurrentResearcher) -> Researcher:
    """The signed-in researcher, if their role may manage studies and participants."""
    if researcher.role not in MANAGING_ROLES:
        raise HTTPException(403, NOT_FOR_ASSISTANTS)
    return researcher


ManagingResearcher = Annotated[Researcher, Depends(managing_researcher)]


NOT_ASSIGNED = (
    "This study's monitor and session controls are for researchers, and for the assistants an "
    "administrator assigned to the study."
)


def study_staff(slug: str, researcher: CurrentResearcher, db: DbDep) -> Researcher:
    """The signed-in researcher, if they may watch study ``slug`` and control its sessions: a
    researcher or administrator, or an assistant assigned to the study."""
    if researcher.role in MANAGING_ROLES or is_assigned(db, researcher, slug):
        return researcher
    raise HTTPException(403, NOT_ASSIGNED)


def is_assigned(db: Session, researcher: Researcher, slug: str) -> bool:
    """Whether the researcher is an assistant assigned to the study ``slug``."""
    assigned = (
        select(StudyAssistant.study_id)
        .join(Study, Study.id == StudyAssistant.study_id)
        .where(StudyAssistant.researcher_id == researcher.id, Study.slug == slug)
    )
    return researcher.role == Role.ASSISTANT and db.scalar(assigned) is not None


StudyStaff = Annotated[Researcher, Depends(study_staff)]


def may_manage(researcher: Researcher) -> bool:
    """Whether the researcher's role sees codes, links, code and exports."""
    return researcher.role in MANAGING_ROLES


def administrator(researcher: CurrentResearcher) -> Researcher:
    """The signed-in researcher, if they are an administrator (accounts are theirs alone)."""
    if researcher.role != Role.ADMINISTRATOR:
        raise HTTPException(403, "Accounts are managed by administrators.")
    return researcher


Administrator = Annotated[Researcher, Depends(administrator)]


def actor_of(researcher: Researcher) -> str:
    """How the audit log names a researcher."""
    return f"researcher:{researcher.id}"


def current_study(participant: CurrentParticipant, db: DbDep) -> StudyFile:
    """The study file the participant is enrolled under (its version, validated)."""
    return study_of(db.get_one(StudyVersion, participant.study_version_id))


CurrentStudy = Annotated[StudyFile, Depends(current_study)]


def current_group(participant: CurrentParticipant, study: CurrentStudy) -> Group:
    """The participant's group in their study."""
    return study.group(participant.group_key)


CurrentGroup = Annotated[Group, Depends(current_group)]


def current_session(participant: CurrentParticipant, db: DbDep) -> StudySession:
    """The session the participant is in or waiting for."""
    session = session_of(db, participant)
    if session is None:
        raise HTTPException(404, "This session does not exist.")
    return session


CurrentSession = Annotated[StudySession, Depends(current_session)]

"""A participant's page for researchers (their sessions, clocks, runs, timings, answers, interview
and tags), a session's editing history, a run's page, and the participant's exclusion or the
deletion of their data; each change audited with its reason."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, HTTPException, Path, Query, Request
from fastapi.responses import RedirectResponse, Response
from sqlalchemy.orm import Session

from app.core.security import verify_csrf
from app.core.templating import render
from app.deps import DbDep, ManagingResearcher, PostedForm, StudyStaff, actor_of, may_manage
from app.editor.service import run_curve
from app.experts import service as experts
from app.models import Participant, Researcher, Run
from app.participants import service
from app.participation.service import exclude, participant_in_study, session_of, version_of
from app.studies.service import study_of

router = APIRouter(prefix="/researcher/studies/{slug}/participants", dependencies=[Depends(verify_csrf)])

RowId = Annotated[int, Path(ge=1, le=2**31 - 1)]
SessionNumber = Annotated[int, Path(ge=1, le=1000)]
DONE = {
    "pause": "Session {number}'s clock is paused.",
    "resume": "Session {number}'s clock runs again.",
    "extend": "Session {number} has more time.",
    "submit": "Session {number} is submitted: the participant goes on to what follows it.",
    "reopen": "Session {number} is open in the editor again; its clock runs.",
    "exclude": "The participant is excluded from the analysis; their study goes on as before.",
    "delete": "The participant's data is deleted; a tombstone and the audit log's rows remain.",
    "interview": "The interview answers are saved.",
    "tag": "Session {number}'s submission is tagged.",
    "untag": "The tag is taken off session {number}'s submission.",
}


def done_message(done: str) -> str | None:
    """What the last action did, from the ``done=action-number`` the redirect carries."""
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
    """The participant's page, with what went wrong with the last action, if anything."""
    context = {
        "researcher": researcher,
        "manages": may_manage(researcher),
        "slug": slug,
        "view": service.participant_view(db, participant),
        "done": done_message(request.query_params.get("done", "")),
        "problem": problem,
        "suggested_tags": experts.SUGGESTED_TAGS,
    }
    return render(request, "participants/participant.html", context, status_code)


def done(slug: str, number: int, action: str, session_number: int = 0) -> RedirectResponse:
    """Back to the participant's page, saying what was done."""
    return RedirectResponse(
        f"/researcher/studies/{slug}/participants/{number}?done={action}-{session_number}", 303
    )


@router.get("/{number}")
def show_participant(
    request: Request, slug: str, number: RowId, researcher: StudyStaff, db: DbDep
) -> Response:
    """Who the participant is, where they are, and each session's clock, runs and answers
    (assistants see the clocks and controls, not the code)."""
    return participant_page(request, db, researcher, slug, found_participant(db, slug, number))


@router.get("/{number}/sessions/{session_number}/history")
def session_history(
    request: Request,
    slug: str,
    number: RowId,
    session_number: SessionNumber,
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
    return render(request, "participants/history.html", context)


def found_run(db: Session, slug: str, number: int, run_id: int) -> tuple[Participant, Run]:
    """The participant and one of their test runs, or a 404."""
    participant = found_participant(db, slug, number)
    run = service.run_of(db, participant, run_id)
    if run is None:
        raise HTTPException(404, f"P{number:04d} has no run #{run_id}.")
    return participant, run


@router.get("/{number}/runs/{run_id}")
def show_run(
    request: Request, slug: str, number: RowId, run_id: RowId, researcher: ManagingResearcher, db: DbDep
) -> Response:
    """One test run: its code (the error's line marked), its curve, its scores, how it ended, and
    the test game of its trained agent."""
    participant, run = found_run(db, slug, number, run_id)
    context = {
        "researcher": researcher,
        "slug": slug,
        "participant": participant,
        "run": run,
        "lines": (run.source or "").splitlines(),
        "curve": run_curve(db, run.id),
    }
    return render(request, "participants/run.html", context)


@router.get("/{number}/runs/{run_id}/replay")
def run_replay(slug: str, number: RowId, run_id: RowId, researcher: ManagingResearcher, db: DbDep) -> Any:
    """The test game of the run's trained agent, as the participant's player shows it."""
    _, run = found_run(db, slug, number, run_id)
    game = (run.result or {}).get("replay")
    if not game:
        raise HTTPException(
            404, f"Run #{run_id} has no game to watch: it did not finish with a trained agent."
        )
    return game


@router.post("/{number}/exclude")
def exclude_participant(
    request: Request, slug: str, number: RowId, researcher: ManagingResearcher, form: PostedForm, db: DbDep
) -> Response:
    """Exclude the participant from the analysis, with the reason (audited); the study goes on."""
    participant = found_participant(db, slug, number)
    try:
        exclude(db, participant, actor_of(researcher), form.get("reason", ""))
    except ValueError as error:
        return participant_page(request, db, researcher, slug, participant, str(error), 400)
    return done(slug, number, "exclude")


@router.post("/{number}/delete")
def delete_participant(
    request: Request, slug: str, number: RowId, researcher: ManagingResearcher, form: PostedForm, db: DbDep
) -> Response:
    """Delete the participant's data on their request (``confirm`` must be their pseudonym)."""
    participant = found_participant(db, slug, number)
    if form.get("confirm", "").strip().upper() != participant.pseudonym:
        problem = f"To delete, type {participant.pseudonym} in the confirmation box."
        return participant_page(request, db, researcher, slug, participant, problem, 400)
    try:
        service.delete_on_request(db, participant, actor_of(researcher), form.get("reason", ""))
    except ValueError as error:
        return participant_page(request, db, researcher, slug, participant, str(error), 400)
    return done(slug, number, "delete")


@router.post("/{number}/interview")
def save_interview(
    request: Request, slug: str, number: RowId, researcher: ManagingResearcher, form: PostedForm, db: DbDep
) -> Response:
    """Store the interview answers the researcher typed in (fields named after the questions' keys)."""
    participant = found_participant(db, slug, number)
    study = study_of(version_of(db, participant))
    try:
        experts.save_interview(db, participant, study, form, researcher.id, actor_of(researcher))
    except ValueError as error:
        return participant_page(request, db, researcher, slug, participant, str(error), 400)
    return done(slug, number, "interview")


@router.post("/{number}/sessions/{session_number}/tags")
def tag_submission(
    request: Request,
    slug: str,
    number: RowId,
    session_number: SessionNumber,
    researcher: ManagingResearcher,
    form: PostedForm,
    db: DbDep,
) -> Response:
    """Tag the session's submission (``tag``, an optional ``note``), or take a tag off (``remove``)."""
    participant = found_participant(db, slug, number)
    submission = service.submission_of(db, participant, session_number)
    if submission is None:
        problem = f"Session {session_number} has no submission to tag yet."
        return participant_page(request, db, researcher, slug, participant, problem, 409)
    actor = actor_of(researcher)
    if form.get("remove"):
        experts.remove_tag(db, participant, submission, form["remove"], actor)
        return done(slug, number, "untag", session_number)
    try:
        experts.add_tag(
            db, participant, submission, form.get("tag", ""), form.get("note", ""), researcher.id, actor
        )
    except ValueError as error:
        return participant_page(request, db, researcher, slug, participant, str(error), 400)
    return done(slug, number, "tag", session_number)

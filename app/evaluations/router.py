"""A study's evaluations in the browser: start (or resume) them, follow their progress, cancel
them, and download the report with its verdicts."""

from __future__ import annotations

import json
from typing import Annotated
from urllib.parse import urlencode

from fastapi import APIRouter, Depends, HTTPException, Query, Request
from fastapi.responses import RedirectResponse, Response
from sqlalchemy.orm import Session

from app.core.security import verify_csrf
from app.core.templating import render
from app.deps import DbDep, ManagingResearcher, PostedForm, actor_of
from app.evaluations import service
from app.models import Researcher

router = APIRouter(prefix="/researcher/studies/{slug}/evaluations", dependencies=[Depends(verify_csrf)])
MAX_REPETITIONS = 1000


def found_progress(db: Session, slug: str) -> service.Progress:
    """The study's evaluations, or a 404."""
    try:
        return service.progress(db, slug)
    except LookupError as error:
        raise HTTPException(404, str(error)) from None


def progress_page(
    request: Request,
    db: Session,
    researcher: Researcher,
    slug: str,
    problem: str | None = None,
    status: int = 200,
) -> Response:
    """The progress page, with what went wrong with the last action, if anything."""
    context = {
        "researcher": researcher,
        "slug": slug,
        "progress": found_progress(db, slug),
        "rules": service.RULES,
        "problem": problem,
        "done": request.query_params.get("done"),
    }
    return render(request, "evaluations/progress.html", context, status)


@router.get("")
def show(request: Request, slug: str, researcher: ManagingResearcher, db: DbDep) -> Response:
    """Every evaluation of the study: repetitions done, running, failed; time left; verdicts."""
    return progress_page(request, db, researcher, slug)


@router.post("")
def start(
    request: Request, slug: str, researcher: ManagingResearcher, form: PostedForm, db: DbDep
) -> Response:
    """Evaluate the study (again): what is missing is made, the rest kept."""
    try:
        repetitions = parse_repetitions(form.get("repetitions", ""))
        launch = service.evaluate_study(db, slug, actor_of(researcher), repetitions)
    except ValueError as error:
        return progress_page(request, db, researcher, slug, str(error), 400)
    except LookupError as error:
        raise HTTPException(404, str(error)) from None
    done = (
        f"{launch.created} new, {launch.resumed} resumed, {launch.kept} kept, {len(launch.skipped)} skipped"
    )
    return RedirectResponse(f"/researcher/studies/{slug}/evaluations?{urlencode({'done': done})}", 303)


@router.post("/cancel")
def cancel(slug: str, researcher: ManagingResearcher, db: DbDep) -> Response:
    """Cancel every queued and running repetition of the study's evaluations."""
    try:
        count = service.cancel(db, slug, actor_of(researcher))
    except LookupError as error:
        raise HTTPException(404, str(error)) from None
    done = urlencode({"done": f"{count} repetitions cancelled"})
    return RedirectResponse(f"/researcher/studies/{slug}/evaluations?{done}", 303)


@router.get("/report.json")
def report(
    slug: str, researcher: ManagingResearcher, db: DbDep, download: Annotated[bool, Query()] = False
) -> Response:
    """One record per participant's agent, with its baseline, scores and verdict (and the rule)."""
    try:
        records = service.report(db, slug)
    except LookupError as error:
        raise HTTPException(404, str(error)) from None
    headers = {"Content-Disposition": f'attachment; filename="{slug}-evaluations.json"'} if download else {}
    return Response(json.dumps(records, indent=2), media_type="application/json", headers=headers)


def parse_repetitions(text: str) -> int | None:
    """The repetitions asked for (blank: the procedure's own), or ValueError saying what is allowed."""
    if not text.strip():
        return None
    if not (text.strip().isascii() and text.strip().isdigit()) or not 1 <= int(text) <= MAX_REPETITIONS:
        raise ValueError(
            f"Give the repetitions as a whole number from 1 to {MAX_REPETITIONS}, or leave it blank."
        )
    return int(text)

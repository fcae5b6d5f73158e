"""The researchers' study pages: load a study file from the browser, see its versions, enrol
participants (their codes and links shown once, as a printable sheet or a CSV)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Path, Query, Request
from fastapi.responses import RedirectResponse, Response
from sqlalchemy.orm import Session

from app.core.listings import csv_download, page_count
from app.core.security import verify_csrf
from app.core.templating import render
from app.deps import DbDep, ManagingResearcher, PostedForm, SettingsDep, actor_of
from app.experts import service as experts
from app.models import StudyVersion
from app.participation.service import (
    Enrolment,
    audit_participant,
    enrol,
    participant_in_study,
    personal_link,
    withdraw,
)
from app.studies import service
from app.studies.schemas import StudyFileError

router = APIRouter(prefix="/researcher/studies", dependencies=[Depends(verify_csrf)])

PARTICIPANTS_PER_PAGE = 100
MAX_ENROLMENT = 500
"""Participants one form enrols at most (a sheet of slips, printed at once)."""
SLIP_FIELDS = ("pseudonym", "code", "link", "group", "order")


@router.get("/load")
def load_form(request: Request, manager: ManagingResearcher) -> Response:
    """The form for a study file: pasted, or picked from disk (read into the form by the page)."""
    return render(request, "studies/load.html", {"researcher": manager, "text": "", "filename": ""})


@router.post("/load")
def load(request: Request, manager: ManagingResearcher, form: PostedForm, db: DbDep) -> Response:
    """Check the study file as `sasslab study check` does; if valid, load it as a version."""
    text, filename = form.get("study", ""), form.get("filename", "").strip() or "study file"
    try:
        version, is_new = service.load_from_browser(db, text, filename, actor_of(manager))
    except StudyFileError as error:
        context = {"researcher": manager, "text": text, "filename": filename, "problems": error.problems}
        return render(request, "studies/load.html", context, status_code=400)
    outcome = "new" if is_new else "unchanged"
    return RedirectResponse(f"/researcher/studies/{version.study.slug}?{outcome}={version.number}", 303)


@router.get("/{slug}")
def study_page(
    request: Request,
    slug: str,
    manager: ManagingResearcher,
    db: DbDep,
    page: Annotated[int, Query(ge=1, le=10**6)] = 1,
) -> Response:
    """A study's versions (frozen or not, participants in each), the enrolment form, and a
    page of its participants, each with a withdrawal form."""
    versions = loaded_versions(db, slug)
    participants, total = service.participants_page(db, slug, page, PARTICIPANTS_PER_PAGE)
    context = {
        "researcher": manager,
        "study": versions[0][0].study,
        "versions": versions,
        "loaded": {key: request.query_params.get(key) for key in ("new", "unchanged")},
        "withdrawn": request.query_params.get("withdrawn"),
        "max_enrolment": MAX_ENROLMENT,
        "participants": participants,
        "page": page,
        "pages": page_count(total, PARTICIPANTS_PER_PAGE),
        "total": total,
    }
    return render(request, "studies/study.html", context)


def loaded_versions(db: Session, slug: str) -> list[tuple[StudyVersion, int]]:
    """The study's versions (newest first) with their participant counts, or a 404."""
    versions = service.versions_of(db, slug)
    if not versions:
        raise HTTPException(404, f"No study {slug!r} is loaded.")
    return versions


@router.get("/{slug}/diff")
def diff_page(
    request: Request,
    slug: str,
    manager: ManagingResearcher,
    db: DbDep,
    old: Annotated[int, Query(alias="from", ge=1, le=2**31 - 1)],
    new: Annotated[int, Query(alias="to", ge=1, le=2**31 - 1)],
) -> Response:
    """What changed in the study file from one version to another."""
    lines = service.version_diff(db, slug, old, new)
    if lines is None:
        raise HTTPException(404, f"The study {slug!r} has no version {old} or no version {new}.")
    context = {"researcher": manager, "slug": slug, "old": old, "new": new, "lines": lines}
    return render(request, "studies/diff.html", context)


@router.post("/{slug}/participants/{number}/withdraw")
def withdraw_participant(
    slug: str,
    number: Annotated[int, Path(ge=1, le=2**31 - 1)],
    manager: ManagingResearcher,
    form: PostedForm,
    db: DbDep,
) -> Response:
    """Withdraw a participant of this study, with the reason (their data stay, their order is
    given to the next one enrolled)."""
    reason = form.get("reason", "").strip()
    if not reason:
        raise HTTPException(400, "Give the reason for the withdrawal; it goes into the audit log.")
    participant = participant_in_study(db, slug, number)
    if participant is None:
        raise HTTPException(404, f"The study {slug!r} has no participant P{number:04d}.")
    if participant.withdrawn_at is None:
        withdraw(db, participant, actor_of(manager), reason[:1000])
    return RedirectResponse(f"/researcher/studies/{slug}?withdrawn={participant.pseudonym}", 303)


@router.post("/{slug}/enrol")
def enrol_participants(
    request: Request,
    slug: str,
    manager: ManagingResearcher,
    form: PostedForm,
    db: DbDep,
    settings: SettingsDep,
) -> Response:
    """Enrol N participants in the newest version: their slips to print, or a CSV to save."""
    count = parse_count(form.get("count", ""))
    version = service.latest_version(db, slug)
    if version is None:
        raise HTTPException(404, f"No study {slug!r} is loaded.")
    enrolled = enrol(db, version, count)
    for entry in enrolled:
        joined = entry.participant
        detail = {"group": joined.group_key, "order": joined.condition_order}
        audit_participant(db, joined, actor_of(manager), "participant_enrolled", detail=detail)
    rows = [slip(settings.base_url, entry) for entry in enrolled]
    if form.get("format") == "csv":
        return csv_download(f"{slug}-v{version.number}-participants.csv", SLIP_FIELDS, rows)
    context = {"researcher": manager, "study": version.study, "version": version, "slips": rows}
    return render(request, "studies/slips.html", context)


def parse_count(text: str) -> int:
    """The number of participants asked for, or a 400 saying what is allowed."""
    if not (text.isascii() and text.strip().isdigit()) or not 1 <= int(text) <= MAX_ENROLMENT:
        raise HTTPException(400, f"Enrol a whole number of participants from 1 to {MAX_ENROLMENT}.")
    return int(text)


def slip(base_url: str, entry: Enrolment) -> dict[str, str]:
    """What one participant's slip says (and one CSV row)."""
    participant = entry.participant
    return {
        "pseudonym": participant.pseudonym,
        "code": entry.code,
        "link": personal_link(base_url, entry.token),
        "group": participant.group_key,
        "order": " then ".join(participant.condition_order),
    }


@router.get("/{slug}/submissions.csv")
def submissions_export(slug: str, manager: ManagingResearcher, db: DbDep) -> Response:
    """Every submission of the study with its development time and tags, as CSV."""
    loaded_versions(db, slug)
    return csv_download(
        f"{slug}-submissions.csv", experts.SUBMISSION_COLUMNS, experts.submission_rows(db, slug)
    )


@router.get("/{slug}/interview.csv")
def interview_export(slug: str, manager: ManagingResearcher, db: DbDep) -> Response:
    """Every interview answer typed in for the study's participants, as CSV."""
    loaded_versions(db, slug)
    return csv_download(f"{slug}-interview.csv", experts.INTERVIEW_COLUMNS, experts.interview_rows(db, slug))

"""Loading study files into versions, and reading a version back as a validated study."""

from __future__ import annotations

import json
from pathlib import Path

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.diffs import unified_lines
from app.core.hashing import text_sha256
from app.models import AuditEvent, Participant, Study, StudyVersion
from app.studies.schemas import StudyFile, parse_study


def definition_sha256(study: StudyFile) -> str:
    """A fingerprint of what a study means (comments and layout of the file do not count)."""
    canonical = json.dumps(study.as_dict(), sort_keys=True, separators=(",", ":"))
    return text_sha256(canonical)


def load_study(db: Session, text: str, source: str = "study file") -> StudyVersion:
    """The version holding this study file: an existing one if unchanged, else a new one.

    Raises StudyFileError, listing every problem, when the file is not a valid study.
    """
    version, _ = stored_version(db, parse_study(text, source), text)
    return version


def stored_version(db: Session, study_file: StudyFile, text: str) -> tuple[StudyVersion, bool]:
    """The version of a parsed study file, and whether it was made now (False: unchanged)."""
    study = db.scalar(select(Study).where(Study.slug == study_file.slug))
    if study is None:
        study = Study(slug=study_file.slug, title=study_file.title)
        db.add(study)
        db.flush()
    digest = definition_sha256(study_file)
    existing = db.scalar(
        select(StudyVersion).where(StudyVersion.study_id == study.id, StudyVersion.sha256 == digest)
    )
    if existing is not None:
        return existing, False
    number = (
        db.scalar(select(func.max(StudyVersion.number)).where(StudyVersion.study_id == study.id)) or 0
    ) + 1
    study.title = study_file.title
    version = StudyVersion(
        study_id=study.id, number=number, definition=study_file.as_dict(), source=text, sha256=digest
    )
    db.add(version)
    db.flush()
    return version, True


def load_study_path(db: Session, path: str | Path) -> StudyVersion:
    """``load_study`` for a file on disk."""
    path = Path(path)
    return load_study(db, path.read_text(encoding="utf-8"), path.name)


def latest_version(db: Session, slug: str) -> StudyVersion | None:
    """The newest version of the study ``slug``."""
    return db.scalar(
        select(StudyVersion)
        .join(Study)
        .where(Study.slug == slug)
        .order_by(StudyVersion.number.desc())
        .limit(1)
    )


def study_of(version: StudyVersion) -> StudyFile:
    """The version's study file, validated again (it was valid when stored)."""
    return StudyFile.model_validate(version.definition)


def freeze(version: StudyVersion) -> None:
    """Mark the version frozen: participants are enrolled under it from now on."""
    if version.frozen_at is None:
        version.frozen_at = utcnow()


def load_from_browser(db: Session, text: str, filename: str, actor: str) -> tuple[StudyVersion, bool]:
    """``load_study`` for a researcher's upload, audited; the version and whether it is new.

    Raises StudyFileError, listing every problem, when the text is not a valid study.
    """
    version, is_new = stored_version(db, parse_study(text, filename), text)
    db.add(
        AuditEvent(
            actor=actor,
            action="study_loaded" if is_new else "study_unchanged",
            study_version_id=version.id,
            detail={"file": filename, "version": version.number, "sha256": version.sha256},
        )
    )
    return version, is_new


def versions_of(db: Session, slug: str) -> list[tuple[StudyVersion, int]]:
    """The study's versions, newest first, each with how many participants it has."""
    counts = (
        select(Participant.study_version_id, func.count().label("n"))
        .group_by(Participant.study_version_id)
        .subquery()
    )
    rows = db.execute(
        select(StudyVersion, func.coalesce(counts.c.n, 0))
        .join(Study)
        .outerjoin(counts, counts.c.study_version_id == StudyVersion.id)
        .where(Study.slug == slug)
        .order_by(StudyVersion.number.desc())
    ).all()
    return [(version, int(count)) for version, count in rows]


def version_diff(db: Session, slug: str, old: int, new: int) -> list[tuple[str, str]] | None:
    """The diff of two versions' files (see diffs.unified_lines); None if either is missing."""
    texts = {}
    for number in (old, new):
        version = db.scalar(
            select(StudyVersion).join(Study).where(Study.slug == slug, StudyVersion.number == number)
        )
        if version is None:
            return None
        texts[number] = version.source
    return unified_lines(texts[old], texts[new], f"version {old}", f"version {new}")


def participants_page(
    db: Session, slug: str, page: int, per_page: int
) -> tuple[list[tuple[Participant, int]], int]:
    """One page of the study's participants (newest first) with their version's number, and
    how many there are in all."""
    query = select(Participant, StudyVersion.number).join(StudyVersion).join(Study).where(Study.slug == slug)
    total = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = db.execute(
        query.order_by(Participant.id.desc()).offset((page - 1) * per_page).limit(per_page)
    ).all()
    return [(participant, int(number)) for participant, number in rows], int(total)

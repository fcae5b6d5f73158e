"""Researcher accounts and what the overview shows of each study."""

from __future__ import annotations

import re
from typing import Any

from sqlalchemy import delete, func, select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.security import DUMMY_PASSWORD_HASH, hash_password, verify_password
from app.core.timestamps import iso_utc
from app.models import (
    AuditEvent,
    Participant,
    Researcher,
    Role,
    Run,
    Study,
    StudyAssistant,
    StudySession,
    StudyVersion,
)
from app.runs.service import last_worker_seen, workers_alive

USERNAME = re.compile(r"[A-Za-z0-9._-]{1,64}")


def create_researcher(db: Session, username: str, password: str, role: Role = Role.RESEARCHER) -> Researcher:
    """A new account; ValueError if the name is taken or the password too short."""
    if len(password) < 10:
        raise ValueError("A password needs at least 10 characters.")
    if db.scalar(select(Researcher.id).where(Researcher.username == username)) is not None:
        raise ValueError(f"The username {username!r} is taken.")
    researcher = Researcher(username=username, password_hash=hash_password(password), role=role.value)
    db.add(researcher)
    db.flush()
    return researcher


def set_password(db: Session, username: str, password: str, role: Role = Role.ADMINISTRATOR) -> Researcher:
    """Create the account, or give an existing one this password."""
    researcher = db.scalar(select(Researcher).where(Researcher.username == username))
    if researcher is None:
        return create_researcher(db, username, password, role)
    researcher.password_hash = hash_password(password)
    return researcher


def authenticate(db: Session, username: str, password: str) -> Researcher | None:
    """The researcher with these credentials, or None."""
    researcher = db.scalar(select(Researcher).where(Researcher.username == username))
    # A missing account costs the same scrypt as a wrong password: the time tells no names.
    stored = researcher.password_hash if researcher is not None else DUMMY_PASSWORD_HASH
    if not verify_password(password, stored) or researcher is None:
        return None
    researcher.last_login_at = utcnow()
    return researcher


def overview(db: Session, researcher: Researcher) -> list[dict[str, Any]]:
    """Every study (for an assistant, those assigned to them) with its versions, its participants
    and where each of them is."""
    studies = []
    for study in visible_studies(db, researcher):
        version_ids = [v.id for v in study.versions]
        participants = db.scalars(
            select(Participant).where(Participant.study_version_id.in_(version_ids)).order_by(Participant.id)
        ).all()
        studies.append(
            {
                "study": study,
                "versions": study.versions,
                "participants": [participant_row(db, p) for p in participants],
            }
        )
    return studies


def participant_row(db: Session, participant: Participant) -> dict[str, Any]:
    """One participant's line in the overview."""
    session = db.scalar(
        select(StudySession).where(
            StudySession.participant_id == participant.id, StudySession.number == participant.session_number
        )
    )
    runs = 0 if session is None else db.scalar(select(func.count(Run.id)).where(Run.session_id == session.id))
    return {
        "participant": participant,
        "session": session,
        "runs": runs,
        "version": db.get(StudyVersion, participant.study_version_id),
    }


def worker_status(db: Session, silent_after: float) -> dict[str, Any]:
    """Whether a worker is taking runs, when one last beat, and how many runs failed for want of one."""
    seen = last_worker_seen(db)
    failed = db.scalar(select(func.count(Run.id)).where(Run.error_kind == "unavailable")) or 0
    return {
        "alive": workers_alive(db, silent_after),
        "last_seen": iso_utc(seen) if seen else None,
        "unavailable_runs": failed,
    }


def visible_studies(db: Session, researcher: Researcher) -> list[Study]:
    """The studies the researcher works on: all of them, or an assistant's assigned ones."""
    query = select(Study).order_by(Study.id)
    if researcher.role == Role.ASSISTANT:
        query = query.join(StudyAssistant, StudyAssistant.study_id == Study.id).where(
            StudyAssistant.researcher_id == researcher.id
        )
    return list(db.scalars(query))


def assignments(db: Session) -> dict[int, set[str]]:
    """Each assistant's assigned studies' slugs, by account id."""
    rows = db.execute(select(StudyAssistant.researcher_id, Study.slug).join(Study))
    assigned: dict[int, set[str]] = {}
    for researcher_id, slug in rows:
        assigned.setdefault(researcher_id, set()).add(slug)
    return assigned


def assign_studies(db: Session, assistant: Researcher, slugs: set[str], actor: str) -> None:
    """Assign the assistant exactly these studies (audited, before and after)."""
    if assistant.role != Role.ASSISTANT:
        raise ValueError(f"{assistant.username} is a {assistant.role}: only assistants are assigned studies.")
    studies = {study.slug: study for study in db.scalars(select(Study))}
    unknown = sorted(slugs - set(studies))
    if unknown:
        raise ValueError(f"No study {unknown[0]!r} is loaded.")
    before = assignments(db).get(assistant.id, set())
    if before == slugs:
        return
    db.execute(delete(StudyAssistant).where(StudyAssistant.researcher_id == assistant.id))
    for slug in sorted(slugs):
        db.add(StudyAssistant(researcher_id=assistant.id, study_id=studies[slug].id))
    detail = {"username": assistant.username, "before": sorted(before), "after": sorted(slugs)}
    db.add(AuditEvent(actor=actor, action="assistant_assigned", detail=detail))


def accounts(db: Session) -> list[Researcher]:
    """Every researcher account, by name."""
    return list(db.scalars(select(Researcher).order_by(Researcher.username)))


def add_account(db: Session, username: str, role: str, password: str, actor: str) -> Researcher:
    """A new account, audited; ValueError saying what is wrong with the name, role or password."""
    username = username.strip()
    if not USERNAME.fullmatch(username):
        raise ValueError("A username is 1 to 64 letters, digits, dots, dashes or underscores.")
    researcher = create_researcher(db, username, password, parse_role(role))
    db.add(AuditEvent(actor=actor, action="account_created", detail={"username": username, "role": role}))
    return researcher


def change_role(db: Session, researcher: Researcher, role: str, actor: str) -> None:
    """Give the account another role, audited (before and after); signing it out everywhere."""
    new = parse_role(role)
    before = researcher.role
    if before == new:
        return
    if before == Role.ADMINISTRATOR and administrators(db) == 1:
        raise ValueError("This is the last administrator: make another one first.")
    researcher.role = new.value
    researcher.session_epoch += 1  # its open sessions end: the new role applies at once
    detail = {"username": researcher.username, "before": before, "after": new.value}
    db.add(AuditEvent(actor=actor, action="role_changed", detail=detail))


def administrators(db: Session) -> int:
    """How many administrator accounts there are."""
    return int(db.scalar(select(func.count(Researcher.id)).where(Researcher.role == Role.ADMINISTRATOR)) or 0)


def parse_role(role: str) -> Role:
    """The role named, or ValueError listing the roles."""
    try:
        return Role(role)
    except ValueError:
        raise ValueError(f"No role {role!r}; one of {', '.join(r.value for r in Role)}.") from None

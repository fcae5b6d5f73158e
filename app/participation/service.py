"""Enrolment (balanced groups and condition orders), where a participant is, and moving them on.

The participant row stores the page they are on; timed moves (a session opening, a
deadline passing) are applied whenever their page is looked up, so a refresh, a crash or
another machine always lands on the same page.
"""

from __future__ import annotations

import hashlib
import random
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import TypeVar

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.errors import FormErrors
from app.core.security import new_code, new_token, normalise_code, token_sha256
from app.models import (
    AuditEvent,
    Consent,
    Demographics,
    PageEvent,
    Participant,
    SessionStatus,
    StudySession,
    StudyVersion,
)
from app.participation import flow
from app.studies.schemas import Group, StudyFile
from app.studies.service import freeze, study_of

DEGREES = (
    "high school",
    "bachelor's student",
    "bachelor's degree",
    "master's student",
    "master's degree",
    "doctoral student",
    "doctorate",
    "other",
)
GENDERS = ("female", "male", "non-binary", "another", "prefer not to say")
RL_EXPERIENCE = ("none", "heard of it", "took a course", "used it in a project", "research in RL")
CHOICES = {"gender": GENDERS, "degree": DEGREES, "rl_experience": RL_EXPERIENCE}
AGE_RANGE = range(16, 121)
T = TypeVar("T")


@dataclass(frozen=True)
class Enrolment:
    """A new participant and the secret of their personal link (shown once, never stored)."""

    participant: Participant
    token: str


def enrol(db: Session, version: StudyVersion, count: int = 1) -> list[Enrolment]:
    """Enrol ``count`` participants, each given the least-used group and condition order."""
    study = study_of(version)
    freeze(version)
    return [enrol_one(db, version, study) for _ in range(count)]


def enrol_one(db: Session, version: StudyVersion, study: StudyFile) -> Enrolment:
    """One participant with a fresh code and link, sessions planned in their order."""
    group, order_index, order = assign(db, version, study)
    number = (
        db.scalar(select(func.max(Participant.enrolment)).where(Participant.study_version_id == version.id))
        or 0
    ) + 1
    token = new_token()
    participant = Participant(
        study_version_id=version.id,
        code=unused_code(db),
        token_sha256=token_sha256(token),
        enrolment=number,
        group_key=group.key,
        condition_order=list(order),
        order_index=order_index,
        page="consent",
        session_number=1,
    )
    db.add(participant)
    db.flush()
    plan_sessions(db, participant, study, group)
    return Enrolment(participant, token)


def unused_code(db: Session) -> str:
    """A participant code nobody has (a clash among 2^40 codes is rare, not impossible)."""
    while True:
        code = new_code()
        if db.scalar(select(Participant.id).where(Participant.code == code)) is None:
            return code


def assign(db: Session, version: StudyVersion, study: StudyFile) -> tuple[Group, int, tuple[str, ...]]:
    """The group and order with the fewest active participants (weights respected, ties random).

    Withdrawn participants are not counted, so their places are filled again.
    """
    rows = db.execute(
        select(Participant.group_key, Participant.order_index).where(
            Participant.study_version_id == version.id, Participant.withdrawn_at.is_(None)
        )
    ).all()
    per_group = Counter(row[0] for row in rows)
    group = least_used(study.groups, lambda g: per_group[g.key] / g.weight)
    orders = flow.condition_orders(group.conditions, study.sessions.order)
    per_order = Counter(row[1] for row in rows if row[0] == group.key)
    index = least_used(list(range(len(orders))), lambda i: per_order[i])
    return group, index, orders[index]


def least_used(options: list[T], load: Callable[[T], float]) -> T:
    """One of the options with the smallest load, chosen at random among equals."""
    smallest = min(load(option) for option in options)
    return random.SystemRandom().choice([option for option in options if load(option) == smallest])


def plan_sessions(db: Session, participant: Participant, study: StudyFile, group: Group) -> None:
    """A session row per condition; the first opens at once, the others when the previous ends."""
    limit = study.sessions.time_limit_minutes
    for number, condition in enumerate(participant.condition_order, start=1):
        db.add(
            StudySession(
                participant_id=participant.id,
                number=number,
                domain=group.domain,
                condition=condition,
                status=SessionStatus.WAITING.value,
                opens_at=participant.enrolled_at if number == 1 else None,
                time_limit_seconds=None if limit is None else limit * 60,
            )
        )
    db.flush()


def by_token(db: Session, token: str) -> Participant | None:
    """The participant whose personal link holds ``token``."""
    return db.scalar(select(Participant).where(Participant.token_sha256 == token_sha256(token)))


def by_code(db: Session, typed: str) -> Participant | None:
    """The participant with this code, however it was typed."""
    return db.scalar(select(Participant).where(Participant.code == normalise_code(typed)))


def session_of(db: Session, participant: Participant, number: int | None = None) -> StudySession | None:
    """The participant's session ``number`` (their current one by default)."""
    number = participant.session_number if number is None else number
    return db.scalar(
        select(StudySession).where(
            StudySession.participant_id == participant.id, StudySession.number == number
        )
    )


def version_of(db: Session, participant: Participant) -> StudyVersion:
    """The study version the participant is enrolled under."""
    return db.get_one(StudyVersion, participant.study_version_id)


def resolve_page(db: Session, participant: Participant, now: datetime | None = None) -> str:
    """Where the participant is now, after any move that time has made."""
    now = now or utcnow()
    participant.last_seen_at = now
    if participant.page == flow.WAIT:
        session = session_of(db, participant)
        if session is not None and session.opens_at is not None and session.opens_at <= now:
            session.status = SessionStatus.OPEN.value
            participant.page = "tutorial"
    return participant.page


def enter_page(db: Session, participant: Participant, page: str, session_id: int | None) -> PageEvent:
    """Record the page's entry, once per visit (a reload of an open visit records nothing)."""
    event = open_visit(db, participant.id, page, session_id)
    if event is None:
        event = PageEvent(participant_id=participant.id, session_id=session_id, page=page)
        db.add(event)
        db.flush()
    return event


def open_visit(db: Session, participant_id: int, page: str, session_id: int | None) -> PageEvent | None:
    """The visit of this page not yet submitted, if any."""
    return db.scalar(
        select(PageEvent)
        .where(
            PageEvent.participant_id == participant_id,
            PageEvent.page == page,
            PageEvent.session_id.is_(None) if session_id is None else PageEvent.session_id == session_id,
            PageEvent.submitted_at.is_(None),
        )
        .order_by(PageEvent.id.desc())
        .limit(1)
    )


def leave_page(db: Session, participant: Participant, page: str, now: datetime | None = None) -> str:
    """Submit ``page``: stamp its visit and move the participant to the next page."""
    now = now or utcnow()
    session = session_of(db, participant)
    session_id = session.id if session is not None and page in flow.PER_SESSION else None
    event = open_visit(db, participant.id, page, session_id) or enter_page(db, participant, page, session_id)
    event.submitted_at = now
    study = study_of(version_of(db, participant))
    last = participant.session_number >= study.session_count()
    participant.page = flow.page_after(page, bool(study.likert.items), last)
    if participant.page == flow.WAIT and page != "demographics":
        open_next_session(db, participant, study, now)
    if participant.page == flow.DONE and session is not None:
        session.status = SessionStatus.DONE.value
    return participant.page


def open_next_session(db: Session, participant: Participant, study: StudyFile, now: datetime) -> None:
    """The current session is done; the next opens after the study's spacing."""
    current = session_of(db, participant)
    if current is not None:
        current.status = SessionStatus.DONE.value
    participant.session_number += 1
    following = session_of(db, participant)
    if following is not None:
        following.opens_at = now + timedelta(days=study.sessions.spacing_days)


def give_consent(db: Session, participant: Participant, study: StudyFile, agreed: bool) -> None:
    """Store the consent record of the study's text version, or refuse without agreement."""
    if not agreed:
        raise FormErrors(
            {"agree": "To take part, tick the box to say you agree; otherwise you may close this page."}
        )
    if participant.consent is not None:
        return
    text_sha = hashlib.sha256(study.consent.text.encode()).hexdigest()
    db.add(Consent(participant_id=participant.id, version=study.consent.version, text_sha256=text_sha))
    db.flush()


def save_demographics(
    db: Session, participant: Participant, study: StudyFile, form: Mapping[str, str]
) -> Demographics:
    """Validate and store the answers; each may be left blank (stored as NULL)."""
    answers, errors = parse_demographics(form, study.demographics)
    if errors:
        raise FormErrors(errors)
    if participant.demographics is not None:
        return participant.demographics
    row = Demographics(participant_id=participant.id, **answers)
    db.add(row)
    db.flush()
    return row


def parse_demographics(form: Mapping[str, str], asked: list[str]) -> tuple[dict[str, object], dict[str, str]]:
    """The answers by field (None when blank) and the problems by field."""
    answers: dict[str, object] = {}
    errors: dict[str, str] = {}
    for name in asked:
        value = (form.get(name) or "").strip()
        if not value:
            answers[name] = None
        elif name == "age":
            if not value.isdigit() or int(value) not in AGE_RANGE:
                errors[name] = (
                    f"Give your age in whole years ({AGE_RANGE[0]}-{AGE_RANGE[-1]}), or leave it blank."
                )
            else:
                answers[name] = int(value)
        elif name in CHOICES and value not in CHOICES[name]:
            errors[name] = "Choose one of the options, or leave it blank."
        else:
            answers[name] = value[:255]
    return answers, errors


def withdraw(db: Session, participant: Participant, actor: str, reason: str | None = None) -> None:
    """Withdraw the participant; their place in the balancing is given to the next enrolled."""
    participant.withdrawn_at = utcnow()
    participant.page = flow.WITHDRAWN
    db.add(
        AuditEvent(
            actor=actor,
            action="withdraw",
            participant_id=participant.id,
            study_version_id=participant.study_version_id,
            reason=reason,
        )
    )

"""Enrolment (balanced groups and condition orders), where a participant is, and moving them on.

The participant row stores the page they are on, and ``advance`` alone moves it along the
flow's table (flow.py). Timed moves (a session opening, a deadline passing) are applied
whenever their page is looked up, so a refresh, a crash or another machine always lands on
the same page; the deadline scheduler applies them for the browsers that are gone.
"""

from __future__ import annotations

import random
import re
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any, TypeVar

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.security import code_digest, code_of_token, new_token, token_sha256
from app.core.timestamps import iso_utc
from app.editor import service as editor
from app.models import (
    AuditEvent,
    Page,
    PageEvent,
    Participant,
    SessionStatus,
    Study,
    StudySession,
    StudyVersion,
)
from app.participation import flow
from app.studies.schemas import Group, StudyFile
from app.studies.service import freeze, study_of

T = TypeVar("T")


@dataclass(frozen=True)
class Enrolment:
    """A new participant and the secret of their personal link (shown once, never stored)."""

    participant: Participant
    token: str

    @property
    def code(self) -> str:
        """The participant's code (the link's other form, never stored either)."""
        return code_of_token(self.token)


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
    token, digest = unused_token(db)
    participant = Participant(
        study_version_id=version.id,
        code_digest=digest,
        token_sha256=token_sha256(token),
        enrolment=number,
        group_key=group.key,
        condition_order=list(order),
        order_index=order_index,
        page=flow.first_page(study).value,
        session_number=1,
    )
    db.add(participant)
    db.flush()
    plan_sessions(db, participant, study, group)
    return Enrolment(participant, token)


def unused_token(db: Session) -> tuple[str, str]:
    """A fresh link secret whose code nobody has (a clash among 2^40 codes is rare, not
    impossible), and that code's digest."""
    while True:
        token = new_token()
        digest = code_digest(code_of_token(token))
        if db.scalar(select(Participant.id).where(Participant.code_digest == digest)) is None:
            return token, digest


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


def personal_link(base_url: str, token: str) -> str:
    """A participant's personal link at the address the platform is served at."""
    return f"{base_url.rstrip('/')}/join/{token}"


def by_token(db: Session, token: str) -> Participant | None:
    """The participant whose personal link holds ``token``."""
    return db.scalar(select(Participant).where(Participant.token_sha256 == token_sha256(token)))


def by_code(db: Session, typed: str) -> Participant | None:
    """The participant with this code, however it was typed."""
    return db.scalar(select(Participant).where(Participant.code_digest == code_digest(typed)))


def by_pseudonym(db: Session, typed: str) -> Participant | None:
    """The participant researchers see as ``P0007`` (any case, leading zeros optional)."""
    match = re.fullmatch(r"P(\d{1,9})", typed.strip().upper())
    return None if match is None else db.get(Participant, int(match.group(1)))


def session_of(db: Session, participant: Participant, number: int | None = None) -> StudySession | None:
    """The participant's session ``number`` (their current one by default)."""
    number = participant.session_number if number is None else number
    return db.scalar(
        select(StudySession).where(
            StudySession.participant_id == participant.id, StudySession.number == number
        )
    )


def participant_in_study(db: Session, slug: str, number: int) -> Participant | None:
    """Participant ``number`` (their row id, as in P0007) if they belong to the study ``slug``."""
    return db.scalar(
        select(Participant).join(StudyVersion).join(Study).where(Participant.id == number, Study.slug == slug)
    )


def version_of(db: Session, participant: Participant) -> StudyVersion:
    """The study version the participant is enrolled under."""
    return db.get_one(StudyVersion, participant.study_version_id)


def resolve_page(
    db: Session, participant: Participant, study: StudyFile, now: datetime | None = None
) -> Page:
    """Where the participant is now, after the moves time has made: a session opened, a deadline passed."""
    now = now or utcnow()
    participant.last_seen_at = now
    session = session_of(db, participant)
    if session is None:
        return Page(participant.page)
    if participant.page == Page.WAIT and session.opens_at is not None and session.opens_at <= now:
        session.status = SessionStatus.OPEN.value
        advance(db, participant, study, now)
    elif participant.page == Page.EDITOR:
        submit_if_due(db, participant, study, session, now)
    return Page(participant.page)


def submit_if_due(
    db: Session,
    participant: Participant,
    study: StudyFile,
    session: StudySession,
    now: datetime | None = None,
) -> bool:
    """Submit the session if its deadline and grace have passed (a request found it late)."""
    now = now or utcnow()
    return editor.is_overdue(session, now) and submit_session(
        db, participant, study, session, automatic=True, now=now
    )


def submit_session(
    db: Session,
    participant: Participant,
    study: StudyFile,
    session: StudySession,
    automatic: bool,
    now: datetime | None = None,
    by: tuple[str, str] | None = ("scheduler", "the deadline passed"),
) -> bool:
    """Submit the session's last saved code and move the participant on from the editor; False if it
    was submitted already (by the participant's click, the scheduler or another request). ``by``:
    who submitted an automatic submission, and why (None: the caller audits it)."""
    now = now or utcnow()
    group = study.group(participant.group_key)
    if editor.submit(db, session, participant, group, automatic, now, by) is None:
        return False
    if participant.page == Page.EDITOR:
        advance(db, participant, study, now)
    return True


def submit_due_sessions(db: Session, now: datetime | None = None) -> list[int]:
    """Submit every running session past its deadline and grace, moving its participant on; their ids."""
    now = now or utcnow()
    done = []
    for session in editor.overdue_sessions(db, now):
        participant = db.get_one(Participant, session.participant_id)
        study = study_of(version_of(db, participant))
        if submit_session(db, participant, study, session, automatic=True, now=now):
            done.append(session.id)
    return done


def enter_page(db: Session, participant: Participant, page: Page, session: StudySession) -> PageEvent:
    """Record the page's entry, once per visit (a reload of an open visit records nothing)."""
    event = open_visit(db, participant, page, session)
    if event is None:
        event = PageEvent(
            participant_id=participant.id, session_id=visit_session_id(page, session), page=page.value
        )
        db.add(event)
        db.flush()
    return event


def open_visit(db: Session, participant: Participant, page: Page, session: StudySession) -> PageEvent | None:
    """The visit of this page not yet submitted, if any."""
    session_id = visit_session_id(page, session)
    return db.scalar(
        select(PageEvent)
        .where(
            PageEvent.participant_id == participant.id,
            PageEvent.page == page,
            PageEvent.session_id.is_(None) if session_id is None else PageEvent.session_id == session_id,
            PageEvent.submitted_at.is_(None),
        )
        .order_by(PageEvent.id.desc())
        .limit(1)
    )


def visit_session_id(page: Page, session: StudySession) -> int | None:
    """The session a page's visits belong to: the current one for a session's pages, else none."""
    return session.id if flow.in_session(page) else None


def leave_page(
    db: Session,
    participant: Participant,
    study: StudyFile,
    session: StudySession,
    now: datetime | None = None,
) -> Page:
    """Submit the participant's page: stamp its visit and move them to the next page."""
    now = now or utcnow()
    page = Page(participant.page)
    event = open_visit(db, participant, page, session) or enter_page(db, participant, page, session)
    event.submitted_at = now
    return advance(db, participant, study, now)


def advance(db: Session, participant: Participant, study: StudyFile, now: datetime | None = None) -> Page:
    """Move the participant from their page to the next one the study shows, ending the session when
    that page was its last (the next one then opens after the study's spacing)."""
    now = now or utcnow()
    page = Page(participant.page)
    last = participant.session_number >= study.session_count()
    following = flow.following(page, study, last)
    if flow.leaves_session(page, following):
        end_session(db, participant, study, opens_next=not last, now=now)
    return _move(participant, following)


def end_session(
    db: Session, participant: Participant, study: StudyFile, opens_next: bool, now: datetime
) -> None:
    """The current session is done; the next (if any) opens after the study's spacing."""
    current = session_of(db, participant)
    if current is not None:
        current.status = SessionStatus.DONE.value
    if not opens_next:
        return
    participant.session_number += 1
    next_session = session_of(db, participant)
    if next_session is not None:
        next_session.opens_at = now + timedelta(days=study.sessions.spacing_days)


def return_to_editor(participant: Participant) -> Page:
    """Send the participant back to their current session's editor (a researcher reopened it): the
    flow's one step backwards."""
    return _move(participant, Page.EDITOR)


def _move(participant: Participant, page: Page) -> Page:
    """Put the participant on ``page``: the one place that writes ``participant.page``."""
    participant.page = page.value
    return page


def exclude(db: Session, participant: Participant, actor: str, reason: str) -> None:
    """Exclude the participant from the analysis, with the reason (audited); their study goes on."""
    if not reason.strip():
        raise ValueError("Give the reason for the exclusion; it goes into the audit log.")
    if participant.excluded_at is not None:
        return
    before = standing(participant)
    participant.excluded_at = utcnow()
    participant.excluded_reason = reason.strip()[:1000]
    detail = {"before": before, "after": standing(participant)}
    audit_participant(db, participant, actor, "exclude", participant.excluded_reason, detail)


def withdraw(db: Session, participant: Participant, actor: str, reason: str | None = None) -> None:
    """Withdraw the participant; their place in the balancing is given to the next enrolled."""
    before = standing(participant)
    participant.withdrawn_at = utcnow()
    _move(participant, Page.WITHDRAWN)
    audit_participant(
        db, participant, actor, "withdraw", reason, {"before": before, "after": standing(participant)}
    )


def standing(participant: Participant) -> dict[str, Any]:
    """What withdrawing or excluding a participant changes, as the audit log records it."""
    return {
        "page": participant.page,
        "session_number": participant.session_number,
        "withdrawn_at": iso_utc(participant.withdrawn_at),
        "excluded_at": iso_utc(participant.excluded_at),
    }


def audit_participant(
    db: Session,
    participant: Participant,
    actor: str,
    action: str,
    reason: str | None = None,
    detail: dict[str, Any] | None = None,
) -> None:
    """One audit event about a participant (editor.service.audit is the one about a session)."""
    db.add(
        AuditEvent(
            actor=actor,
            action=action,
            participant_id=participant.id,
            study_version_id=participant.study_version_id,
            reason=reason,
            detail=detail,
        )
    )

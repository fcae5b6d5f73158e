"""A participant as researchers see them (each session's clock, runs, page timings, development
time, answers, submission and tags; the interview), a session's editing history, and deleting a
participant's data on their request."""

from __future__ import annotations

import secrets
from dataclasses import dataclass, field
from datetime import datetime

from sqlalchemy import ColumnElement, delete, func, select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.diffs import unified_lines
from app.core.hashing import text_sha256
from app.editor import service as editor
from app.experts import service as experts
from app.experts.service import Effort
from app.models import (
    Base,
    CodeSnapshot,
    Consent,
    Demographics,
    Evaluation,
    InterviewAnswer,
    LikertAnswer,
    PageEvent,
    Participant,
    Run,
    StudySession,
    StudyVersion,
    Submission,
    SubmissionTag,
    TlxResponse,
)
from app.monitor.service import time_left
from app.participation.service import audit_participant
from app.studies.schemas import InterviewQuestion
from app.studies.service import study_of


@dataclass
class SessionView:
    """One session with what a researcher needs to see of it."""

    session: StudySession
    remaining_seconds: float | None
    runs: list[Run]
    snapshots: int
    tlx: TlxResponse | None
    likert: list[LikertAnswer]
    visits: list[PageEvent]
    """The session's page visits, in order: the page timings."""
    effort: Effort | None
    submission: Submission | None
    tags: list[SubmissionTag] = field(default_factory=list)

    @property
    def editing(self) -> bool:
        """Whether the participant is in this session's editor (its clock can be changed)."""
        return self.session.status == "editing"

    @property
    def reopenable(self) -> bool:
        """Whether the session is submitted with its questionnaires still to come."""
        return self.session.status == "submitted"


@dataclass
class ParticipantView:
    """A participant of a study, their version's number, their sessions and their interview."""

    participant: Participant
    version: StudyVersion
    sessions: list[SessionView]
    questions: list[InterviewQuestion]
    answers: dict[str, InterviewAnswer]
    once_visits: list[PageEvent]
    """Page visits outside the sessions (consent, demographics, the waits, the end)."""


def participant_view(db: Session, participant: Participant, now: datetime | None = None) -> ParticipantView:
    """Everything of the participant's sessions a researcher looks at."""
    now = now or utcnow()
    mine = select(StudySession).where(StudySession.participant_id == participant.id)
    sessions = [session_view(db, session, now) for session in db.scalars(mine.order_by(StudySession.number))]
    tags = experts.tags_of(db, [view.submission.id for view in sessions if view.submission])
    for view in sessions:
        view.tags = tags.get(view.submission.id, []) if view.submission else []
    version = db.get_one(StudyVersion, participant.study_version_id)
    outside = select(PageEvent).where(
        PageEvent.participant_id == participant.id, PageEvent.session_id.is_(None)
    )
    return ParticipantView(
        participant,
        version,
        sessions,
        experts.interview_questions(study_of(version)),
        experts.interview_answers(db, participant),
        list(db.scalars(outside.order_by(PageEvent.id))),
    )


def session_view(db: Session, session: StudySession, now: datetime) -> SessionView:
    """One session's clock, runs, editing history's length, timings and questionnaire answers."""
    snapshots = db.scalar(select(func.count()).where(CodeSnapshot.session_id == session.id)) or 0
    answers = select(LikertAnswer).where(LikertAnswer.session_id == session.id)
    visits = select(PageEvent).where(PageEvent.session_id == session.id)
    return SessionView(
        session,
        time_left(session, now),
        editor.session_runs(db, session.id),
        int(snapshots),
        db.scalar(select(TlxResponse).where(TlxResponse.session_id == session.id)),
        list(db.scalars(answers.order_by(LikertAnswer.position))),
        list(db.scalars(visits.order_by(PageEvent.id))),
        experts.effort_of(db, session, now),
        db.scalar(select(Submission).where(Submission.session_id == session.id)),
    )


def run_of(db: Session, participant: Participant, run_id: int) -> Run | None:
    """One of the participant's test runs."""
    return db.scalar(
        select(Run)
        .join(StudySession, StudySession.id == Run.session_id)
        .where(Run.id == run_id, StudySession.participant_id == participant.id)
    )


# --- a session's editing history --------------------------------------------------------------


@dataclass
class History:
    """A session's saved versions of the code, two of them compared, and its submission."""

    snapshots: list[CodeSnapshot]
    old: CodeSnapshot | None
    new: CodeSnapshot | None
    lines: list[tuple[str, str]]
    submission: Submission | None


def history(db: Session, session: StudySession, old_id: int | None, new_id: int | None) -> History:
    """The session's snapshots in order, and the diff from ``old_id`` to ``new_id`` (by default
    from the first to the last). ValueError if either is not one of this session's."""
    saved = select(CodeSnapshot).where(CodeSnapshot.session_id == session.id)
    snapshots = list(db.scalars(saved.order_by(CodeSnapshot.id)))
    submission = db.scalar(select(Submission).where(Submission.session_id == session.id))
    if not snapshots:
        return History([], None, None, [], submission)
    by_id = {snapshot.id: snapshot for snapshot in snapshots}
    old = by_id.get(old_id) if old_id is not None else snapshots[0]
    new = by_id.get(new_id) if new_id is not None else snapshots[-1]
    if old is None or new is None:
        raise ValueError("That version of the code is not one of this session's.")
    lines = unified_lines(old.source, new.source, f"#{old.seq} {old.reason}", f"#{new.seq} {new.reason}")
    return History(snapshots, old, new, lines, submission)


def submission_of(db: Session, participant: Participant, session_number: int) -> Submission | None:
    """The submission of the participant's session ``session_number``."""
    return db.scalar(
        select(Submission)
        .join(StudySession, StudySession.id == Submission.session_id)
        .where(StudySession.participant_id == participant.id, StudySession.number == session_number)
    )


# --- deletion on request ------------------------------------------------------------------------


def delete_on_request(db: Session, participant: Participant, actor: str, reason: str) -> dict[str, int]:
    """Remove everything recorded of the participant (their code's digest, consent, demographics,
    sessions with their code, runs, submissions and answers, page visits, interview) and keep the
    row as a tombstone, withdrawn and unable to sign in; one audit row says what was removed.

    The tombstone keeps the study's counts right (enrolled, withdrawn, the balancing) and the
    audit rows that name the participant in place, so the hash chain stays whole.
    """
    if not reason.strip():
        raise ValueError(
            "Give the reason (such as the participant's request and its date); it goes into the audit log."
        )
    if participant.deleted_at is not None:
        raise ValueError(f"{participant.pseudonym}'s data was deleted already.")
    removed = removal_counts(db, participant)
    session_ids = select(StudySession.id).where(StudySession.participant_id == participant.id)
    submissions = select(Submission.id).where(Submission.session_id.in_(session_ids))
    db.execute(
        delete(Evaluation).where(
            (Evaluation.submission_id.in_(submissions)) | (Evaluation.participant_id == participant.id)
        )
    )
    db.execute(delete(StudySession).where(StudySession.participant_id == participant.id))
    for model in (PageEvent, InterviewAnswer, Consent, Demographics):
        db.execute(delete(model).where(model.participant_id == participant.id))
    now = utcnow()
    # Digests of a secret nobody holds: the old code and link stop working, the columns stay unique.
    participant.code_digest = text_sha256(f"deleted:{secrets.token_hex(16)}")
    participant.token_sha256 = text_sha256(f"deleted:{secrets.token_hex(16)}")
    participant.withdrawn_at = participant.withdrawn_at or now
    participant.deleted_at = now
    participant.session_epoch += 1
    participant.page = "withdrawn"
    audit_participant(
        db, participant, actor, "delete_on_request", reason.strip()[:1000], {"removed": removed}
    )
    db.flush()
    db.expire(participant)
    return removed


def removal_counts(db: Session, participant: Participant) -> dict[str, int]:
    """How many rows of each kind deleting the participant removes."""
    session_ids = select(StudySession.id).where(StudySession.participant_id == participant.id)

    def count(model: type[Base], where: ColumnElement[bool]) -> int:
        return int(db.scalar(select(func.count()).select_from(model).where(where)) or 0)

    return {
        "sessions": count(StudySession, StudySession.participant_id == participant.id),
        "snapshots": count(CodeSnapshot, CodeSnapshot.session_id.in_(session_ids)),
        "submissions": count(Submission, Submission.session_id.in_(session_ids)),
        "runs": count(Run, Run.session_id.in_(session_ids)),
        "tlx": count(TlxResponse, TlxResponse.session_id.in_(session_ids)),
        "likert": count(LikertAnswer, LikertAnswer.session_id.in_(session_ids)),
        "page_visits": count(PageEvent, PageEvent.participant_id == participant.id),
        "interview_answers": count(InterviewAnswer, InterviewAnswer.participant_id == participant.id),
        "demographics": count(Demographics, Demographics.participant_id == participant.id),
        "consent": count(Consent, Consent.participant_id == participant.id),
    }

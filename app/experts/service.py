"""Interview answers typed in by researchers, researchers' tags on submissions, and the time a
participant spent developing each session's agent, computed from its history.

Development time is read off what the platform recorded, not asked: a session's timeline is
its editor visits, code snapshots (autosaves come within 2 s of typing) and test runs. The time
between two consecutive moments counts as active unless it is longer than IDLE_SECONDS (the
participant was away) or falls in a researcher's pause; the time a test run was queued or
running is shown apart, as waiting on runs.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import ColumnElement, delete, select
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.core.timestamps import iso_utc
from app.models import (
    AuditEvent,
    CodeSnapshot,
    InterviewAnswer,
    Page,
    PageEvent,
    Participant,
    Run,
    RunKind,
    SessionStatus,
    Study,
    StudySession,
    StudyVersion,
    Submission,
    SubmissionTag,
)
from app.participation.service import audit_participant
from app.runs.service import updated
from app.studies.schemas import InterviewQuestion, StudyFile

IDLE_SECONDS = 300.0
"""A gap longer than this between two recorded moments is time away, not development."""
SUGGESTED_TAGS = (
    "representational",
    "symmetry",
    "transitional",
    "distance-shaping",
    "direction-shaping",
    "potential-based",
)
"""The paper's notions of similarity, and common kinds of shaping: offered, never required."""
TAG_RULE = "lower-case letters, digits and hyphens, up to 64"

Interval = tuple[float, float]


@dataclass(frozen=True)
class Effort:
    """A session's development time, in seconds."""

    active: float
    """Editing and thinking, the gaps to the next recorded moment no longer than IDLE_SECONDS."""
    waiting: float
    """Test runs queued or running."""
    paused: float
    """Stopped by a researcher."""
    span: float
    """From the editor's first opening to the submission (or now)."""


def effort_of(db: Session, session: StudySession, now: datetime | None = None) -> Effort | None:
    """The session's development time; None before its editor was opened."""
    if session.started_at is None:
        return None
    now = now or utcnow()
    end = session.submitted_at or (now if session.status == SessionStatus.EDITING else None)
    moments = session_moments(db, session) + ([end] if end else [])
    origin = session.started_at
    seconds = sorted((moment - origin).total_seconds() for moment in moments)
    if not seconds:
        return Effort(0.0, 0.0, 0.0, 0.0)
    pauses = pause_intervals(db, session, origin, now)
    runs = merged(run_intervals(db, session, origin, now))
    gaps = [(a, b) for a, b in itertools.pairwise(seconds) if 0 < b - a <= IDLE_SECONDS]
    busy = merged(gaps + runs)
    return Effort(
        active=round(length(subtract(subtract(busy, runs), pauses)), 1),
        waiting=round(length(subtract(runs, pauses)), 1),
        paused=round(length(pauses), 1),
        span=round(seconds[-1] - seconds[0] - length(pauses), 1),
    )


def session_moments(db: Session, session: StudySession) -> list[datetime]:
    """The recorded moments of a session's editing: editor visits, snapshots, test runs."""
    visits = db.execute(
        select(PageEvent.entered_at, PageEvent.submitted_at).where(
            PageEvent.session_id == session.id, PageEvent.page == Page.EDITOR
        )
    ).all()
    saves = db.scalars(select(CodeSnapshot.saved_at).where(CodeSnapshot.session_id == session.id)).all()
    runs = db.scalars(
        select(Run.queued_at).where(Run.session_id == session.id, Run.kind == RunKind.TEST)
    ).all()
    moments = [moment for visit in visits for moment in visit if moment is not None]
    return [session.started_at, *moments, *saves, *runs] if session.started_at else []


def pause_intervals(db: Session, session: StudySession, origin: datetime, now: datetime) -> list[Interval]:
    """The session's pauses as researchers made them (from the audit log), in seconds from ``origin``."""
    rows = db.execute(
        select(AuditEvent.action, AuditEvent.at)
        .where(AuditEvent.session_id == session.id, AuditEvent.action.in_(("pause", "resume")))
        .order_by(AuditEvent.id)
    ).all()
    intervals, started = [], None
    for action, at in rows:
        if action == "pause" and started is None:
            started = at
        elif action == "resume" and started is not None:
            intervals.append(((started - origin).total_seconds(), (at - origin).total_seconds()))
            started = None
    if started is not None:
        intervals.append(((started - origin).total_seconds(), (now - origin).total_seconds()))
    return merged(intervals)


def run_intervals(db: Session, session: StudySession, origin: datetime, now: datetime) -> list[Interval]:
    """Each test run from queued to finished (or now), in seconds from ``origin``."""
    rows = db.execute(
        select(Run.queued_at, Run.finished_at).where(Run.session_id == session.id, Run.kind == RunKind.TEST)
    ).all()
    return [
        ((queued - origin).total_seconds(), ((done or now) - origin).total_seconds()) for queued, done in rows
    ]


def merged(intervals: Iterable[Interval]) -> list[Interval]:
    """The union of the intervals, sorted and non-overlapping."""
    out: list[Interval] = []
    for start, end in sorted(intervals):
        if end <= start:
            continue
        if out and start <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], end))
        else:
            out.append((start, end))
    return out


def subtract(intervals: list[Interval], holes: list[Interval]) -> list[Interval]:
    """The parts of the (merged) intervals outside the (merged) holes."""
    out = []
    for start, end in intervals:
        pieces = [(start, end)]
        for hole_start, hole_end in holes:
            pieces = [
                piece
                for a, b in pieces
                for piece in ((a, min(b, hole_start)), (max(a, hole_end), b))
                if piece[1] > piece[0]
            ]
        out.extend(pieces)
    return out


def length(intervals: Iterable[Interval]) -> float:
    """The total length of non-overlapping intervals."""
    return sum(end - start for start, end in intervals)


# --- the interview --------------------------------------------------------------------------


def interview_questions(study: StudyFile) -> list[InterviewQuestion]:
    """The study's interview questions (none without an [interview])."""
    return list(study.interview.questions) if study.interview else []


def interview_answers(db: Session, participant: Participant) -> dict[str, InterviewAnswer]:
    """The answers typed in for the participant, by question key."""
    rows = db.scalars(select(InterviewAnswer).where(InterviewAnswer.participant_id == participant.id))
    return {row.question_key: row for row in rows}


def save_interview(
    db: Session,
    participant: Participant,
    study: StudyFile,
    answers: dict[str, str],
    researcher_id: int,
    actor: str,
) -> list[str]:
    """Store the typed answers (a blank one removes it); the keys of those that changed, audited."""
    questions = interview_questions(study)
    if not questions:
        raise ValueError("This study has no interview questions.")
    stored = interview_answers(db, participant)
    changed = []
    for question in questions:
        text = answers.get(question.key, "").strip()
        row = stored.get(question.key)
        if (row.answer if row else "") == text:
            continue
        if len(text) > 20_000:
            raise ValueError(f"The answer to {question.key!r} is longer than 20,000 characters.")
        changed.append(question.key)
        if not text and row is not None:
            db.delete(row)
        elif row is None:
            db.add(
                InterviewAnswer(
                    participant_id=participant.id,
                    question_key=question.key,
                    question=question.text,
                    answer=text,
                    researcher_id=researcher_id,
                )
            )
        else:
            row.answer, row.question, row.researcher_id, row.updated_at = (
                text,
                question.text,
                researcher_id,
                utcnow(),
            )
    if changed:
        audit_participant(db, participant, actor, "interview", detail={"questions": changed})
    db.flush()
    return changed


# --- tags on submissions ----------------------------------------------------------------------


def tags_of(db: Session, submission_ids: list[int]) -> dict[int, list[SubmissionTag]]:
    """Each submission's tags, alphabetically."""
    if not submission_ids:
        return {}
    tags: dict[int, list[SubmissionTag]] = {}
    rows = db.scalars(
        select(SubmissionTag)
        .where(SubmissionTag.submission_id.in_(submission_ids))
        .order_by(SubmissionTag.tag)
    )
    for row in rows:
        tags.setdefault(row.submission_id, []).append(row)
    return tags


def clean_tag(text: str) -> str:
    """The tag as stored, or ValueError saying what a tag may be."""
    tag = "-".join(text.strip().lower().split())
    if not tag or len(tag) > 64 or not all(c.isascii() and (c.isalnum() or c == "-") for c in tag):
        raise ValueError(f"A tag is {TAG_RULE} (not {text.strip()[:80]!r}).")
    return tag


def add_tag(
    db: Session,
    participant: Participant,
    submission: Submission,
    text: str,
    note: str,
    researcher_id: int,
    actor: str,
) -> SubmissionTag:
    """Tag the submission (once per tag; a second time updates the note), audited."""
    tag = clean_tag(text)
    row = db.scalar(
        select(SubmissionTag).where(SubmissionTag.submission_id == submission.id, SubmissionTag.tag == tag)
    )
    if row is None:
        row = SubmissionTag(submission_id=submission.id, tag=tag, researcher_id=researcher_id)
        db.add(row)
    row.note = note.strip()[:1000] or None
    audit_participant(
        db, participant, actor, "tag", detail={"submission_id": submission.id, "tag": tag, "note": row.note}
    )
    db.flush()
    return row


def remove_tag(db: Session, participant: Participant, submission: Submission, tag: str, actor: str) -> bool:
    """Take the tag off the submission, audited; False if it was not there."""
    gone = updated(
        db,
        delete(SubmissionTag).where(SubmissionTag.submission_id == submission.id, SubmissionTag.tag == tag),
    )
    if gone:
        audit_participant(
            db, participant, actor, "untag", detail={"submission_id": submission.id, "tag": tag}
        )
    return bool(gone)


# --- the experts' export ------------------------------------------------------------------------

SUBMISSION_COLUMNS = (
    "participant",
    "group",
    "session",
    "domain",
    "condition",
    "submitted_at",
    "automatic",
    "submission_sha256",
    "active_minutes",
    "waiting_minutes",
    "paused_minutes",
    "span_minutes",
    "tags",
    "excluded",
)


def of_study(slug: str) -> ColumnElement[bool]:
    """Participants of the study ``slug`` (any version), for a query joining Participant."""
    versions = (
        select(StudyVersion.id).join(Study, Study.id == StudyVersion.study_id).where(Study.slug == slug)
    )
    return Participant.study_version_id.in_(versions)


def submission_rows(db: Session, slug: str, now: datetime | None = None) -> list[dict[str, object]]:
    """One row per submitted session of the study: its development time and its tags."""
    rows = db.execute(
        select(Participant, StudySession, Submission)
        .join(StudySession, StudySession.participant_id == Participant.id)
        .join(Submission, Submission.session_id == StudySession.id)
        .where(of_study(slug))
        .order_by(Participant.id, StudySession.number)
    ).all()
    tags = tags_of(db, [submission.id for _, _, submission in rows])
    found = []
    for participant, session, submission in rows:
        effort = effort_of(db, session, now)
        found.append(
            {
                "participant": participant.pseudonym,
                "group": participant.group_key,
                "session": session.number,
                "domain": session.domain,
                "condition": session.condition,
                "submitted_at": iso_utc(submission.submitted_at),
                "automatic": submission.automatic,
                "submission_sha256": submission.sha256,
                **{
                    f"{name}_minutes": minutes_of(effort, name)
                    for name in ("active", "waiting", "paused", "span")
                },
                "tags": ";".join(tag.tag for tag in tags.get(submission.id, [])),
                "excluded": participant.excluded_at is not None,
            }
        )
    return found


def minutes_of(effort: Effort | None, name: str) -> str:
    """One of the effort's figures in minutes, for the export ("" when unknown)."""
    return "" if effort is None else f"{getattr(effort, name) / 60:.2f}"


INTERVIEW_COLUMNS = ("participant", "group", "question_key", "question", "answer", "updated_at")


def interview_rows(db: Session, slug: str) -> list[dict[str, object]]:
    """Every typed interview answer of the study, one row each."""
    rows = db.execute(
        select(Participant, InterviewAnswer)
        .join(InterviewAnswer, InterviewAnswer.participant_id == Participant.id)
        .where(of_study(slug))
        .order_by(Participant.id, InterviewAnswer.question_key)
    ).all()
    return [
        {
            "participant": participant.pseudonym,
            "group": participant.group_key,
            "question_key": answer.question_key,
            "question": answer.question,
            "answer": answer.answer,
            "updated_at": iso_utc(answer.updated_at),
        }
        for participant, answer in rows
    ]

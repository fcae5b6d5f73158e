"""Typed factories for the run models, with just enough filled in to be stored."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from app.core.db import utcnow
from app.models import Evaluation, Run, RunBatch, RunKind


def request_dict(**overrides: Any) -> dict[str, Any]:
    """A run request as the sandbox receives it."""
    request: dict[str, Any] = {"domain": "pursuit-v1", "condition": "QR", "procedure": "test", "seed": 7}
    return request | overrides


def make_evaluation(**overrides: Any) -> Evaluation:
    """An evaluation of a QR Pursuit agent over three repetitions."""
    fields: dict[str, Any] = {
        "domain": "pursuit-v1",
        "condition": "QR",
        "procedure": "evaluate",
        "seed": 7,
        "repetitions": 3,
        "request": request_dict(procedure="evaluate"),
        "engine_version": "test-engine",
    }
    return Evaluation(**(fields | overrides))


def make_run(**overrides: Any) -> Run:
    """A queued test run of a QR Pursuit agent."""
    fields: dict[str, Any] = {
        "kind": RunKind.TEST.value,
        "domain": "pursuit-v1",
        "condition": "QR",
        "procedure": "test",
        "seed": 7,
        "request": request_dict(),
        "engine_version": "test-engine",
        "limits": {"seconds": 60, "memory_mb": 512},
    }
    return Run(**(fields | overrides))


def make_batch(repetition: int = 0, index: int = 0, emitted_at: datetime | None = None) -> RunBatch:
    """One curve point, 100 games further on per index."""
    return RunBatch(
        repetition=repetition,
        index=index,
        games=100 * (index + 1),
        score=50.0 - index,
        emitted_at=emitted_at or utcnow(),
    )


def make_session(db: Any) -> int:
    """A stored participant session (with its study, version and participant); its id."""
    import uuid

    from app.models import Participant, Study, StudySession, StudyVersion

    name = uuid.uuid4().hex[:12]
    study = Study(slug=f"study-{name}", title="A study")
    db.add(study)
    db.flush()
    version = StudyVersion(study_id=study.id, number=1, definition={}, source="", sha256=name)
    db.add(version)
    db.flush()
    participant = Participant(
        study_version_id=version.id,
        code=name[:9],
        token_sha256=name * 5 + "abcd",
        enrolment=1,
        group_key="g",
        condition_order=["QR"],
        order_index=0,
    )
    db.add(participant)
    db.flush()
    session = StudySession(participant_id=participant.id, number=1, domain="pursuit-v1", condition="QR")
    db.add(session)
    db.flush()
    return session.id


def make_submission(db: Any) -> int:
    """A stored submission of a new session; its id."""
    from app.models import Submission

    submission = Submission(session_id=make_session(db), source="", sha256="0" * 64)
    db.add(submission)
    db.flush()
    return submission.id


def worker_beating(db: Any) -> None:
    """A worker's heartbeat, stamped now: test runs may start (no real worker takes them)."""
    from app.runs.service import beat

    beat(db, "test-worker:1")
    db.commit()

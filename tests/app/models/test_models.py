"""The models against a migrated database: time zones, JSON, constraints, cascades."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta, timezone

import pytest
from sqlalchemy import Engine, delete, func, select, update
from sqlalchemy.exc import IntegrityError, StatementError
from sqlalchemy.orm import Session, selectinload

from app.core.db import make_session_factory
from app.models import Evaluation, Page, Participant, Run, RunBatch, RunStatus, StudySession
from tests.fixtures.runs import make_batch, make_evaluation, make_run, make_session

pytestmark = pytest.mark.db


def reloaded(engine: Engine, run_id: int) -> Run:
    """The run and its batches read back through a new session, so nothing comes from memory."""
    with make_session_factory(engine)() as session:
        return session.get_one(Run, run_id, options=[selectinload(Run.batches)])


def count(db: Session, model: type[Run] | type[RunBatch] | type[Evaluation]) -> int:
    """How many rows the model's table holds."""
    return db.scalar(select(func.count()).select_from(model)) or 0


def test_a_new_run_has_its_defaults(db: Session) -> None:
    run = make_run()
    db.add(run)
    db.commit()
    assert (run.status, run.attempt, run.cancel_requested) == (RunStatus.QUEUED, 0, False)
    assert run.queued_at.tzinfo is not None


def test_aware_datetimes_come_back_aware_in_utc(db: Session, engine: Engine) -> None:
    paris = timezone(timedelta(hours=2))
    started = datetime(2024, 6, 1, 14, 30, 15, 123456, tzinfo=paris)
    run = make_run(started_at=started, queued_at=started - timedelta(minutes=1))
    db.add(run)
    db.commit()
    stored = reloaded(engine, run.id)
    assert stored.started_at == started
    assert stored.started_at is not None and stored.started_at.tzinfo == UTC
    assert stored.started_at.hour == 12
    assert stored.queued_at.tzinfo == UTC


def test_datetimes_compare_as_instants_in_queries(db: Session) -> None:
    now = datetime.now(UTC)
    stale = make_run(status="running", heartbeat_at=now - timedelta(seconds=60))
    alive = make_run(status="running", heartbeat_at=now - timedelta(seconds=5))
    db.add_all([stale, alive])
    db.commit()
    # The cutoff in another zone: the comparison must be between instants, not wall clocks.
    cutoff = (now - timedelta(seconds=30)).astimezone(timezone(timedelta(hours=-5)))
    found = db.scalars(select(Run.id).where(Run.status == "running", Run.heartbeat_at < cutoff)).all()
    assert found == [stale.id]


def test_naive_datetimes_are_refused(db: Session) -> None:
    db.add(make_run(started_at=datetime(2024, 6, 1, 12, 0)))
    with pytest.raises(StatementError, match="naive datetime"):
        db.flush()


def test_json_round_trips_and_none_is_sql_null(db: Session, engine: Engine) -> None:
    result = {
        "batches": [{"games": 100, "score": 0.5, "stderr": None}],
        "agent": "déplacement → proie",
        "lower_is_better": True,
        "average": 1e-12,
    }
    finished, unfinished = make_run(result=result), make_run(result=None)
    db.add_all([finished, unfinished])
    db.commit()
    assert reloaded(engine, finished.id).result == result
    assert reloaded(engine, finished.id).request == finished.request
    assert db.scalars(select(Run.id).where(Run.result.is_(None))).all() == [unfinished.id]


def test_a_curve_point_is_stored_once(db: Session) -> None:
    run = make_run()
    run.batches = [make_batch(repetition=0, index=0), make_batch(repetition=1, index=0)]
    db.add(run)
    db.commit()
    db.add(RunBatch(run_id=run.id, repetition=0, index=0, games=100, score=1.0, emitted_at=run.queued_at))
    with pytest.raises(IntegrityError):
        db.commit()


def test_batches_come_in_repetition_then_index_order(db: Session, engine: Engine) -> None:
    run = make_run()
    run.batches = [make_batch(1, 0), make_batch(0, 1), make_batch(1, 1), make_batch(0, 0)]
    db.add(run)
    db.commit()
    points = [(batch.repetition, batch.index) for batch in reloaded(engine, run.id).batches]
    assert points == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert all(batch.stored_at.tzinfo == UTC for batch in run.batches)


def test_deleting_a_run_in_sql_deletes_its_batches(db: Session) -> None:
    kept, deleted = make_run(), make_run()
    kept.batches, deleted.batches = [make_batch(index=0)], [make_batch(index=0), make_batch(index=1)]
    db.add_all([kept, deleted])
    db.commit()
    # A bulk delete bypasses the ORM's cascade: only ON DELETE CASCADE removes the batches.
    db.execute(delete(Run).where(Run.id == deleted.id))
    db.commit()
    assert db.scalars(select(RunBatch.run_id)).all() == [kept.id]


def test_deleting_an_evaluation_deletes_its_runs_and_their_batches(db: Session) -> None:
    evaluation = make_evaluation()
    evaluation.runs = [make_run(kind="repetition", repetition=r, batches=[make_batch(r)]) for r in range(3)]
    db.add_all([evaluation, make_run()])
    db.commit()
    db.delete(evaluation)
    db.commit()
    assert (count(db, Evaluation), count(db, Run), count(db, RunBatch)) == (0, 1, 0)


def test_a_repetition_has_one_run(db: Session) -> None:
    evaluation = make_evaluation()
    evaluation.runs = [make_run(kind="repetition", repetition=0), make_run(kind="repetition", repetition=0)]
    db.add(evaluation)
    with pytest.raises(IntegrityError):
        db.commit()


def test_test_runs_need_no_evaluation(db: Session) -> None:
    db.add_all([make_run(), make_run()])
    db.commit()
    assert count(db, Run) == 2


@pytest.mark.parametrize(("field", "value"), [("status", "done"), ("kind", "final")])
def test_unknown_statuses_and_kinds_are_refused(db: Session, field: str, value: str) -> None:
    db.add(make_run(**{field: value}))
    with pytest.raises(IntegrityError):
        db.commit()


def test_a_batch_needs_an_existing_run(db: Session) -> None:
    db.add(RunBatch(run_id=123456, repetition=0, index=0, games=1, score=0.0, emitted_at=datetime.now(UTC)))
    with pytest.raises(IntegrityError):
        db.commit()


def test_large_seeds_fit(db: Session, engine: Engine) -> None:
    run = make_run(seed=2**63 - 1)
    db.add(run)
    db.commit()
    assert reloaded(engine, run.id).seed == 2**63 - 1


def test_a_participant_may_be_on_every_page_and_no_other(db: Session) -> None:
    session = db.get_one(StudySession, make_session(db))
    for page in Page:
        db.execute(update(Participant).where(Participant.id == session.participant_id).values(page=page))
    db.commit()
    with pytest.raises(IntegrityError):
        db.execute(update(Participant).where(Participant.id == session.participant_id).values(page="lobby"))


def test_a_run_shows_its_participant_the_error_but_not_the_platforms_detail() -> None:
    failed = make_run(error_kind="exception", error_message="boom", error_line=3, error_detail="trace")
    assert failed.participant_error() == {"kind": "exception", "message": "boom", "line": 3}
    assert make_run().participant_error() is None
    assert make_run(result={"replay": {"frames": [1]}}).has_replay and not make_run().has_replay

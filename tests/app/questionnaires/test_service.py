"""Questionnaire storage: round trips, NULL for blanks, refusals, one answer per session.

On SQLite in memory, or on PostgreSQL when SASSLAB_TEST_DATABASE_URL names a server. The tables
are copied into a metadata of their own beside a one-column sessions table, so these tests need
no participants or studies and leave the shared metadata alone.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from typing import TypeVar

import pytest
from sqlalchemy import Column, Engine, Integer, MetaData, Table, func, inspect, select, text
from sqlalchemy.engine import make_url
from sqlalchemy.exc import IntegrityError, StatementError
from sqlalchemy.orm import Session

from app.core.db import make_engine, make_session_factory, temporary_postgres_database
from app.core.errors import FormErrors
from app.models.base import NAMING_CONVENTION, Base
from app.models.questionnaire import LikertAnswer, TlxResponse
from app.questionnaires import service, tlx
from app.questionnaires.tlx import SCALE_KEYS
from tests.conftest import TEST_DATABASE_URL_ENV
from tests.fixtures.likert import AGAIN
from tests.fixtures.likert import ITEMS as LIKERT_ITEMS

pytestmark = pytest.mark.db

QUESTIONNAIRE_TABLES = ("tlx_responses", "likert_answers")
SESSION_ID = 41
T = TypeVar("T")


ITEMS = [*LIKERT_ITEMS, AGAIN]


@contextmanager
def empty_database() -> Iterator[str]:
    """The URL of a new database: SQLite in memory, or a temporary one on the configured server."""
    server = os.environ.get(TEST_DATABASE_URL_ENV)
    if not server:
        yield "sqlite://"
        return
    with temporary_postgres_database(make_url(server)) as url:
        yield url


@pytest.fixture
def engine() -> Iterator[Engine]:
    """A database with foreign keys enforced, the questionnaire tables and sessions 41-43."""
    with empty_database() as url:
        engine = make_engine(url)
        try:
            create_tables(engine)
            yield engine
        finally:
            engine.dispose()


def create_tables(engine: Engine) -> None:
    """The questionnaire tables beside a one-column sessions table holding sessions 41-43."""
    metadata = MetaData(naming_convention=NAMING_CONVENTION)
    sessions = Table("sessions", metadata, Column("id", Integer, primary_key=True))
    for name in QUESTIONNAIRE_TABLES:
        Base.metadata.tables[name].to_metadata(metadata)
    metadata.create_all(engine)
    with engine.begin() as connection:
        connection.execute(sessions.insert(), [{"id": SESSION_ID + i} for i in range(3)])


@pytest.fixture
def db(engine: Engine) -> Iterator[Session]:
    """A session on the test database."""
    with make_session_factory(engine)() as session:
        yield session


def full_form(seed: int, ratings: dict[str, int]) -> dict[str, str]:
    """A TLX page with every scale rated and every pair answered (the left scale each time)."""
    form = {f"tlx_{key}": str(value) for key, value in ratings.items()}
    form |= {f"pair_{i}": left for i, (left, _right) in enumerate(tlx.pairs_in_order(seed))}
    return form | {"csrf_token": "token"}


RATINGS = {"mental": 85, "physical": 0, "temporal": 60, "performance": 35, "effort": 70, "frustration": 45}


def blind_first_lookup(lookup: Callable[[Session, int], T], nothing: T) -> Callable[[Session, int], T]:
    """lookup, except that its first call finds nothing: the other request's row came just after it."""
    calls = 0

    def first_blind(session: Session, session_id: int) -> T:
        nonlocal calls
        calls += 1
        return nothing if calls == 1 else lookup(session, session_id)

    return first_blind


def stored_tlx(engine: Engine) -> list[TlxResponse]:
    """The TLX rows read through a new session, so nothing comes from memory."""
    with make_session_factory(engine)() as session:
        return list(session.scalars(select(TlxResponse)))


def test_a_weighted_tlx_round_trips_with_its_choices_weights_and_scores(db: Session, engine: Engine) -> None:
    started = datetime(2026, 3, 2, 10, 15, tzinfo=UTC)
    row = service.save_tlx(db, SESSION_ID, full_form(SESSION_ID, RATINGS), weighted=True, started_at=started)
    db.commit()
    [stored] = stored_tlx(engine)
    assert stored.id == row.id and stored.session_id == SESSION_ID
    assert stored.ratings == RATINGS
    assert (stored.widget, stored.weighted, stored.started_at) == ("ticks-21-v1", True, started)
    pairs = tlx.pairs_in_order(SESSION_ID)
    assert stored.pair_choices == [
        {"position": i, "left": left, "right": right, "chosen": left} for i, (left, right) in enumerate(pairs)
    ]
    weights = tlx.weights_from(left for left, _right in pairs)
    assert stored.weights == weights and sum(weights.values()) == 15
    assert stored.raw_score == sum(RATINGS.values()) / 6
    assert stored.weighted_score == sum(RATINGS[k] * weights[k] for k in SCALE_KEYS) / 15
    assert stored.submitted_at.tzinfo is not None


def test_an_unweighted_tlx_stores_no_pairs(db: Session, engine: Engine) -> None:
    form = {f"tlx_{key}": str(value) for key, value in RATINGS.items()}
    service.save_tlx(db, SESSION_ID, form, weighted=False, started_at=None)
    db.commit()
    [stored] = stored_tlx(engine)
    assert (stored.weighted, stored.pair_choices, stored.weights, stored.weighted_score) == (
        False,
        None,
        None,
        None,
    )
    assert stored.raw_score == sum(RATINGS.values()) / 6
    assert stored.started_at is None


def test_blanks_are_stored_as_null_never_zero(db: Session, engine: Engine) -> None:
    pairs = tlx.pairs_in_order(SESSION_ID)
    form = {"tlx_mental": "0", "tlx_physical": "", "pair_0": pairs[0][1], "pair_1": ""}
    service.save_tlx(db, SESSION_ID, form, weighted=True, started_at=None)
    db.commit()
    [stored] = stored_tlx(engine)
    assert stored.ratings == {
        "mental": 0,
        "physical": None,
        "temporal": None,
        "performance": None,
        "effort": None,
        "frustration": None,
    }
    assert stored.pair_choices is not None and len(stored.pair_choices) == 15
    assert [choice["chosen"] for choice in stored.pair_choices] == [pairs[0][1]] + [None] * 14
    assert stored.weights is not None and sum(stored.weights.values()) == 1
    assert (stored.raw_score, stored.weighted_score) == (None, None)


def test_all_ratings_without_all_pairs_has_a_raw_score_only(db: Session) -> None:
    form = full_form(SESSION_ID, RATINGS)
    del form["pair_7"]
    row = service.save_tlx(db, SESSION_ID, form, weighted=True, started_at=None)
    assert row.raw_score is not None and row.weighted_score is None


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("tlx_mental", "7"),
        ("tlx_effort", "-5"),
        ("tlx_bogus", "50"),
        ("pair_0", "banana"),
        ("pair_99", "mental"),
    ],
)
def test_an_invalid_tlx_stores_nothing(db: Session, engine: Engine, field: str, value: str) -> None:
    form = full_form(SESSION_ID, RATINGS) | {field: value}
    with pytest.raises(FormErrors) as caught:
        service.save_tlx(db, SESSION_ID, form, weighted=True, started_at=None)
    assert list(caught.value.errors) == [field]
    db.commit()
    assert stored_tlx(engine) == []


def test_a_choice_outside_its_pair_is_refused(db: Session) -> None:
    pair = tlx.pairs_in_order(SESSION_ID)[5]
    outsider = next(key for key in SCALE_KEYS if key not in pair)
    with pytest.raises(FormErrors) as caught:
        service.save_tlx(db, SESSION_ID, {"pair_5": outsider}, weighted=True, started_at=None)
    assert caught.value.errors == {"pair_5": tlx.CHOICE_ERROR}


def test_a_second_tlx_submit_changes_nothing(db: Session, engine: Engine) -> None:
    first = service.save_tlx(db, SESSION_ID, full_form(SESSION_ID, RATINGS), weighted=True, started_at=None)
    db.commit()
    again = service.save_tlx(db, SESSION_ID, {"tlx_mental": "5"}, weighted=False, started_at=None)
    invalid = service.save_tlx(db, SESSION_ID, {"tlx_mental": "7"}, weighted=False, started_at=None)
    db.commit()
    assert again.id == invalid.id == first.id
    [stored] = stored_tlx(engine)
    assert stored.ratings == RATINGS and stored.weighted


def test_a_concurrent_second_tlx_submit_returns_the_first(
    db: Session, engine: Engine, monkeypatch: pytest.MonkeyPatch
) -> None:
    service.save_tlx(db, SESSION_ID, full_form(SESSION_ID, RATINGS), weighted=True, started_at=None)
    db.commit()
    monkeypatch.setattr(service, "tlx_response", blind_first_lookup(service.tlx_response, None))
    with make_session_factory(engine)() as other:
        row = service.save_tlx(other, SESSION_ID, {"tlx_mental": "5"}, weighted=False, started_at=None)
        other.commit()
        assert row.ratings == RATINGS
    assert len(stored_tlx(engine)) == 1


def test_responses_are_kept_per_session(db: Session, engine: Engine) -> None:
    for offset, value in enumerate(("10", "20")):
        service.save_tlx(db, SESSION_ID + offset, {"tlx_mental": value}, weighted=False, started_at=None)
    db.commit()
    assert sorted((row.session_id, row.mental) for row in stored_tlx(engine)) == [(41, 10), (42, 20)]


def test_the_database_refuses_off_tick_ratings_and_unknown_sessions(db: Session) -> None:
    db.add(TlxResponse(session_id=SESSION_ID, mental=7, widget=tlx.WIDGET))
    with pytest.raises(IntegrityError):
        db.flush()
    db.rollback()
    with pytest.raises(IntegrityError):
        service.save_tlx(db, 999, {"tlx_mental": "50"}, weighted=False, started_at=None)
    db.rollback()


def test_deleting_a_session_deletes_its_answers(db: Session, engine: Engine) -> None:
    service.save_tlx(db, SESSION_ID, {"tlx_mental": "50"}, weighted=False, started_at=None)
    service.save_likert(db, SESSION_ID, ITEMS, "v1", {"likert_useful": "3"})
    db.commit()
    db.execute(text("DELETE FROM sessions WHERE id = :id"), {"id": SESSION_ID})
    db.commit()
    assert db.scalar(select(func.count()).select_from(TlxResponse)) == 0
    assert db.scalar(select(func.count()).select_from(LikertAnswer)) == 0


def stored_likert(engine: Engine) -> list[tuple[str, int, int | None, bool, str]]:
    """The Likert answers read through a new session, in the order shown."""
    with make_session_factory(engine)() as session:
        rows = session.scalars(select(LikertAnswer).order_by(LikertAnswer.session_id, LikertAnswer.position))
        return [(r.item_key, r.position, r.raw_value, r.reverse_keyed, r.instrument_version) for r in rows]


def test_likert_answers_round_trip_raw_with_their_keying(db: Session, engine: Engine) -> None:
    form = {"likert_useful": "10", "likert_complexity": "2", "likert_again": "", "csrf_token": "x"}
    answers = service.save_likert(db, SESSION_ID, ITEMS, "paper-2024-1", form)
    db.commit()
    assert [answer.item_key for answer in answers] == ["useful", "complexity", "again"]
    assert stored_likert(engine) == [
        ("useful", 0, 10, False, "paper-2024-1"),
        ("complexity", 1, 2, True, "paper-2024-1"),
        ("again", 2, None, False, "paper-2024-1"),
    ]


def test_an_empty_likert_page_stores_a_null_per_item(db: Session, engine: Engine) -> None:
    service.save_likert(db, SESSION_ID, ITEMS, "v1", {})
    db.commit()
    assert [raw for _key, _pos, raw, _rev, _ver in stored_likert(engine)] == [None, None, None]


@pytest.mark.parametrize(
    ("field", "value"), [("likert_useful", "0"), ("likert_again", "11"), ("likert_x", "3")]
)
def test_an_invalid_likert_page_stores_nothing(db: Session, engine: Engine, field: str, value: str) -> None:
    with pytest.raises(FormErrors) as caught:
        service.save_likert(db, SESSION_ID, ITEMS, "v1", {"likert_complexity": "4", field: value})
    assert list(caught.value.errors) == [field]
    db.commit()
    assert stored_likert(engine) == []


def test_a_second_likert_submit_changes_nothing(db: Session, engine: Engine) -> None:
    service.save_likert(db, SESSION_ID, ITEMS, "v1", {"likert_useful": "4"})
    db.commit()
    again = service.save_likert(db, SESSION_ID, ITEMS, "v2", {"likert_useful": "9", "likert_again": "1"})
    db.commit()
    assert [(a.item_key, a.raw_value, a.instrument_version) for a in again] == [
        ("useful", 4, "v1"),
        ("complexity", None, "v1"),
        ("again", None, "v1"),
    ]
    assert len(stored_likert(engine)) == 3


def test_a_concurrent_second_likert_submit_returns_the_first(
    db: Session, engine: Engine, monkeypatch: pytest.MonkeyPatch
) -> None:
    service.save_likert(db, SESSION_ID, ITEMS, "v1", {"likert_useful": "4"})
    db.commit()
    monkeypatch.setattr(service, "likert_answers", blind_first_lookup(service.likert_answers, []))
    with make_session_factory(engine)() as other:
        answers = service.save_likert(other, SESSION_ID, ITEMS, "v1", {"likert_useful": "9"})
        other.commit()
        assert [a.raw_value for a in answers] == [4, None, None]
    assert len(stored_likert(engine)) == 3


def test_the_database_refuses_likert_values_outside_one_to_ten(db: Session) -> None:
    db.add(
        LikertAnswer(session_id=SESSION_ID, instrument_version="v1", item_key="a", position=0, raw_value=0)
    )
    with pytest.raises(IntegrityError):
        db.flush()
    db.rollback()


def test_a_session_without_likert_items_stores_nothing(db: Session) -> None:
    assert service.save_likert(db, SESSION_ID, [], "v1", {}) == []


def test_saving_never_commits(db: Session, engine: Engine) -> None:
    service.save_tlx(db, SESSION_ID, {"tlx_mental": "50"}, weighted=False, started_at=None)
    service.save_likert(db, SESSION_ID, ITEMS, "v1", {})
    db.rollback()
    assert stored_tlx(engine) == [] and stored_likert(engine) == []


def test_naive_start_times_are_refused(db: Session) -> None:
    with pytest.raises(StatementError, match="naive datetime"):
        service.save_tlx(db, SESSION_ID, {}, weighted=False, started_at=datetime(2026, 1, 1))


def test_the_tables_fit_the_platform_schema() -> None:
    """With the real sessions table, the whole schema (questionnaires included) is created."""
    pytest.importorskip("app.models.session")
    import app.models  # noqa: F401  (registers every table)

    engine = make_engine("sqlite://")
    Base.metadata.create_all(engine)
    columns = inspect(engine).get_foreign_keys("tlx_responses")
    assert [(fk["referred_table"], fk["referred_columns"]) for fk in columns] == [("sessions", ["id"])]
    assert {fk["referred_table"] for fk in inspect(engine).get_foreign_keys("likert_answers")} == {"sessions"}
    engine.dispose()

"""The questionnaire pages' data and their answers' storage; functions never commit, the caller does.

Answers are stored once per session: a second submit (a double click, the back button, a
second tab) changes nothing and gets the stored answers back, even when both arrive at once.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from datetime import datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.orm import Session

from app.core.db import utcnow
from app.models.base import Base
from app.models.questionnaire import LikertAnswer, TlxResponse
from app.questionnaires import likert, tlx
from app.questionnaires.schemas import LikertItemLike, TlxAnswers
from app.questionnaires.tlx import SCALES, SCALES_BY_KEY, TICKS, WIDGET, Scale


def tlx_context(
    session_id: int,
    weighted: bool,
    form: Mapping[str, str] | None = None,
    errors: dict[str, str] | None = None,
) -> dict[str, Any]:
    """What templates/questionnaires/tlx.html shows; the pairs' order is fixed per session."""
    form, errors = form or {}, errors or {}
    scales = [_scale_view(scale, form, errors) for scale in SCALES]
    pairs = tlx.pairs_in_order(session_id) if weighted else []
    pair_views = [_pair_view(position, pair, form, errors) for position, pair in enumerate(pairs)]
    shown = {view["field"] for view in [*scales, *pair_views]}
    return {
        "scales": scales,
        "ticks": TICKS,
        "weighted": weighted,
        "pairs": pair_views,
        "widget": WIDGET,
        "errors": errors,
        "other_errors": [message for field, message in errors.items() if field not in shown],
    }


def _scale_view(scale: Scale, form: Mapping[str, str], errors: Mapping[str, str]) -> dict[str, Any]:
    """One scale's line: its texts, its ticks (the posted one checked) and its error."""
    field = tlx.rating_field(scale.key)
    chosen = _parsed_or_none(tlx.parse_rating, form.get(field))
    middle = len(TICKS) // 2
    ticks = [
        {
            "value": tick,
            "id": f"{field}_{tick}",
            "checked": tick == chosen,
            "middle": index == middle,
            "label": _tick_label(scale, index, middle),
        }
        for index, tick in enumerate(TICKS)
    ]
    return {
        "key": scale.key,
        "title": scale.title,
        "question": scale.question,
        "left": scale.left,
        "right": scale.right,
        "field": field,
        "ticks": ticks,
        "error": errors.get(field),
    }


def _tick_label(scale: Scale, index: int, middle: int) -> str:
    """A tick's accessible name: where it lies between the anchors, without its number."""
    if index == 0:
        return scale.left
    if index == len(TICKS) - 1:
        return scale.right
    if index == middle:
        return "Middle"
    return f"Toward {scale.left}" if index < middle else f"Toward {scale.right}"


def _pair_view(
    position: int, pair: tuple[str, str], form: Mapping[str, str], errors: Mapping[str, str]
) -> dict[str, Any]:
    """One pairwise comparison: its two scales as shown, the posted one checked, and its error."""
    field = tlx.pair_field(position)
    chosen = _parsed_or_none(lambda raw: tlx.parse_choice(raw, pair), form.get(field))
    options = [
        {"key": key, "title": SCALES_BY_KEY[key].title, "id": f"{field}_{key}", "checked": key == chosen}
        for key in pair
    ]
    return {
        "position": position,
        "number": position + 1,
        "field": field,
        "options": options,
        "error": errors.get(field),
    }


def _parsed_or_none(parse: Callable[[str | None], Any], raw: str | None) -> Any:
    """The posted value to show again, or None when it was blank or invalid."""
    try:
        return parse(raw)
    except ValueError:
        return None


def tlx_response(db: Session, session_id: int) -> TlxResponse | None:
    """The session's stored TLX response, if any."""
    return db.scalars(select(TlxResponse).where(TlxResponse.session_id == session_id)).one_or_none()


def save_tlx(
    db: Session, session_id: int, form: Mapping[str, str], weighted: bool, started_at: datetime | None
) -> TlxResponse:
    """Check and store the posted TLX with its weights and scores; an already answered session's row as is.

    Raises FormErrors (nothing stored) when a rating is off the ticks or a choice is not in its pair.
    """
    existing = tlx_response(db, session_id)
    if existing is not None:
        return existing
    answers = tlx.parse_form(form, weighted, seed=session_id)
    _insert_new(db, TlxResponse, [_tlx_row(session_id, answers, weighted, started_at)], ["session_id"])
    # Ours, or the row of a concurrent submit that was stored first.
    return db.scalars(select(TlxResponse).where(TlxResponse.session_id == session_id)).one()


def _tlx_row(
    session_id: int, answers: TlxAnswers, weighted: bool, started_at: datetime | None
) -> dict[str, Any]:
    """The tlx_responses row for a checked TLX page."""
    weights = tlx.weights_from(choice.chosen for choice in answers.choices) if weighted else None
    return {
        "session_id": session_id,
        **answers.ratings,
        "widget": WIDGET,
        "weighted": weighted,
        "pair_choices": [choice.as_json() for choice in answers.choices] if weighted else None,
        "weights": weights,
        "raw_score": tlx.raw_score(answers.ratings),
        "weighted_score": None if weights is None else tlx.weighted_score(answers.ratings, weights),
        "started_at": started_at,
        "submitted_at": utcnow(),
    }


def likert_context(
    items: Sequence[LikertItemLike],
    form: Mapping[str, str] | None = None,
    errors: dict[str, str] | None = None,
) -> dict[str, Any]:
    """What templates/questionnaires/likert.html shows: the items in order, posted answers checked."""
    form, errors = form or {}, errors or {}
    views = [_item_view(item, form, errors) for item in items]
    shown = {view["field"] for view in views}
    return {
        "items": views,
        "values": list(likert.ITEM_VALUES),
        "errors": errors,
        "other_errors": [message for field, message in errors.items() if field not in shown],
    }


def _item_view(item: LikertItemLike, form: Mapping[str, str], errors: Mapping[str, str]) -> dict[str, Any]:
    """One item: its text and anchors, its ten options (the posted one checked) and its error."""
    field = likert.item_field(item.key)
    chosen = _parsed_or_none(likert.parse_answer, form.get(field))
    options = [
        {"value": value, "id": f"{field}_{value}", "checked": value == chosen} for value in likert.ITEM_VALUES
    ]
    return {
        "key": item.key,
        "text": item.text,
        "left": item.left,
        "right": item.right,
        "field": field,
        "options": options,
        "error": errors.get(field),
    }


def likert_answers(db: Session, session_id: int) -> list[LikertAnswer]:
    """The session's stored Likert answers in the order shown."""
    query = select(LikertAnswer).where(LikertAnswer.session_id == session_id).order_by(LikertAnswer.position)
    return list(db.scalars(query))


def save_likert(
    db: Session, session_id: int, items: Sequence[LikertItemLike], version: str, form: Mapping[str, str]
) -> list[LikertAnswer]:
    """Check and store one answer per item (NULL when blank); an answered session's answers as they are.

    Raises FormErrors (nothing stored) when an answer is not one of 1-10.
    """
    existing = likert_answers(db, session_id)
    if existing:
        return existing
    values = likert.parse_form(items, form)
    now = utcnow()
    rows = [
        {
            "session_id": session_id,
            "instrument_version": version,
            "item_key": value.item_key,
            "position": value.position,
            "raw_value": value.raw_value,
            "reverse_keyed": value.reverse_keyed,
            "submitted_at": now,
        }
        for value in values
    ]
    _insert_new(db, LikertAnswer, rows, ["session_id", "item_key"])
    return likert_answers(db, session_id)


def _insert_new(db: Session, model: type[Base], rows: list[dict[str, Any]], unique: list[str]) -> None:
    """Insert the rows, skipping any whose unique key is already stored (a concurrent submit won)."""
    if not rows:
        return
    # ON CONFLICT DO NOTHING instead of a savepoint: pysqlite's RELEASE of an outermost
    # savepoint commits, and the caller owns the transaction.
    dialect = db.get_bind().dialect.name
    if dialect == "postgresql":
        db.execute(postgresql.insert(model).values(rows).on_conflict_do_nothing(index_elements=unique))
    elif dialect == "sqlite":
        db.execute(sqlite.insert(model).values(rows).on_conflict_do_nothing(index_elements=unique))
    else:
        raise NotImplementedError(f"questionnaire storage on {dialect}")

"""The Likert questionnaire: 10-point items from the study file, answered or left blank."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from app.core.errors import FormErrors
from app.questionnaires.schemas import LikertItemLike, LikertValue

ITEM_VALUES = range(1, 11)
"""The answers an item offers, 1 at its left anchor to 10 at its right."""
FIELD_PREFIX = "likert_"

ANSWER_ERROR = "Please choose a number from 1 to 10, or leave the item blank."
UNKNOWN_ERROR = "This answer is not part of the questionnaire."

_VALUES = {str(value): value for value in ITEM_VALUES}


def item_field(key: str) -> str:
    """The form field of an item's answer."""
    return f"{FIELD_PREFIX}{key}"


def parse_answer(raw: str | None) -> int | None:
    """A posted answer: None when blank, else one of ITEM_VALUES exactly as the page sends it."""
    if raw is None or not raw.strip():
        return None
    if raw not in _VALUES:
        raise ValueError(f"not a Likert answer: {raw!r}")
    return _VALUES[raw]


def scored_value(raw_value: int | None, reverse_keyed: bool) -> int | None:
    """The answer on the construct's direction: reverse-keyed items are flipped (1 <-> 10)."""
    if raw_value is None or not reverse_keyed:
        return raw_value
    return ITEM_VALUES.start + ITEM_VALUES.stop - 1 - raw_value


def parse_form(items: Sequence[LikertItemLike], form: Mapping[str, str]) -> list[LikertValue]:
    """The posted Likert page checked on the server; FormErrors names every field that is wrong."""
    errors: dict[str, str] = {}
    values: list[LikertValue] = []
    for position, item in enumerate(items):
        try:
            raw_value = parse_answer(form.get(item_field(item.key)))
        except ValueError:
            errors[item_field(item.key)] = ANSWER_ERROR
            continue
        values.append(LikertValue(item.key, position, raw_value, item.reverse_keyed))
    expected = {item_field(item.key) for item in items}
    for name in form:
        if name.startswith(FIELD_PREFIX) and name not in expected:
            errors[name] = UNKNOWN_ERROR
    if errors:
        raise FormErrors(errors)
    return values

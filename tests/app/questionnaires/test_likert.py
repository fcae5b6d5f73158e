"""Likert answers: one of 1-10 or blank, checked on the server, reverse keying left to analysis."""

from __future__ import annotations

import pytest

from app.core.errors import FormErrors
from app.questionnaires import likert
from app.questionnaires.schemas import LikertValue
from tests.fixtures.likert import ITEMS


def test_item_values_are_one_to_ten() -> None:
    assert list(likert.ITEM_VALUES) == [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]


def test_answers_parse_and_blanks_are_none() -> None:
    assert [likert.parse_answer(str(v)) for v in range(1, 11)] == list(range(1, 11))
    assert likert.parse_answer(None) is None
    assert likert.parse_answer("") is None


@pytest.mark.parametrize("raw", ["0", "11", "-1", "5.5", "05", "ten", " 3"])
def test_answers_outside_one_to_ten_are_refused(raw: str) -> None:
    with pytest.raises(ValueError):
        likert.parse_answer(raw)


def test_reverse_keyed_answers_flip_only_for_scoring() -> None:
    assert [likert.scored_value(v, True) for v in (1, 5, 10)] == [10, 6, 1]
    assert likert.scored_value(4, False) == 4
    assert likert.scored_value(None, True) is None


def test_the_form_gives_one_value_per_item_in_order() -> None:
    values = likert.parse_form(ITEMS, {"likert_complexity": "2", "csrf_token": "x"})
    assert values == [
        LikertValue("useful", 0, None, False),
        LikertValue("complexity", 1, 2, True),
    ]


def test_the_form_names_every_wrong_field() -> None:
    with pytest.raises(FormErrors) as caught:
        likert.parse_form(ITEMS, {"likert_useful": "0", "likert_complexity": "3", "likert_other": "4"})
    assert set(caught.value.errors) == {"likert_useful", "likert_other"}

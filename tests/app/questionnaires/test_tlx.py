"""The NASA-TLX: the scales' texts, the pairs' order, both scores and the server-side checks."""

from __future__ import annotations

import itertools
from collections import Counter
from fractions import Fraction

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.core.errors import FormErrors
from app.models.questionnaire import TLX_SCALE_KEYS
from app.questionnaires import tlx
from app.questionnaires.tlx import SCALE_KEYS, SCALES, TICKS

ratings_strategy = st.fixed_dictionaries({key: st.sampled_from(TICKS) for key in SCALE_KEYS})
sides_strategy = st.lists(st.booleans(), min_size=15, max_size=15)


def chosen_by(seed: int, take_left: list[bool]) -> list[str]:
    """The scale chosen in each pair shown for seed: the left one where take_left says so."""
    pairs = tlx.pairs_in_order(seed)
    return [left if first else right for (left, right), first in zip(pairs, take_left, strict=True)]


def test_the_scales_are_the_six_of_the_tlx_in_order() -> None:
    assert [(s.key, s.title, s.left, s.right) for s in SCALES] == [
        ("mental", "Mental Demand", "Very Low", "Very High"),
        ("physical", "Physical Demand", "Very Low", "Very High"),
        ("temporal", "Temporal Demand", "Very Low", "Very High"),
        ("performance", "Performance", "Perfect", "Failure"),
        ("effort", "Effort", "Very Low", "Very High"),
        ("frustration", "Frustration", "Very Low", "Very High"),
    ]
    assert [s.question for s in SCALES] == [
        "How mentally demanding was the task?",
        "How physically demanding was the task?",
        "How hurried or rushed was the pace of the task?",
        "How successful were you in accomplishing what you were asked to do?",
        "How hard did you have to work to accomplish your level of performance?",
        "How insecure, discouraged, irritated, stressed, and annoyed were you?",
    ]
    assert SCALE_KEYS == TLX_SCALE_KEYS


def test_a_line_has_21_ticks_from_0_to_100() -> None:
    assert TICKS == (0, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50, 55, 60, 65, 70, 75, 80, 85, 90, 95, 100)
    assert tlx.WIDGET == "ticks-21-v1"


@given(st.integers(min_value=0, max_value=2**63))
def test_every_pair_is_shown_exactly_once(seed: int) -> None:
    pairs = tlx.pairs_in_order(seed)
    assert len(pairs) == 15
    assert Counter(frozenset(pair) for pair in pairs) == Counter(
        frozenset(pair) for pair in itertools.combinations(SCALE_KEYS, 2)
    )
    assert all(left != right for left, right in pairs)


@given(st.integers(min_value=0, max_value=2**63))
def test_the_order_is_the_same_for_the_same_seed(seed: int) -> None:
    assert tlx.pairs_in_order(seed) == tlx.pairs_in_order(seed)


def test_orders_and_sides_vary_between_seeds() -> None:
    orders = [tlx.pairs_in_order(seed) for seed in range(200)]
    assert len({tuple(order) for order in orders}) == 200
    shown = {pair for order in orders for pair in order}
    # Each pair appears with either scale on the left, and in every position.
    assert shown == set(itertools.permutations(SCALE_KEYS, 2))
    for position in range(15):
        assert len({frozenset(order[position]) for order in orders}) == 15
    # Within one order both sides occur: the canonical side is not kept.
    canonical = set(itertools.combinations(SCALE_KEYS, 2))
    for order in orders[:20]:
        assert 0 < sum(pair in canonical for pair in order) < 15


@given(st.integers(min_value=0, max_value=10_000), sides_strategy)
def test_weights_sum_to_15_when_all_pairs_are_chosen(seed: int, take_left: list[bool]) -> None:
    weights = tlx.weights_from(chosen_by(seed, take_left))
    assert set(weights) == set(SCALE_KEYS)
    assert sum(weights.values()) == 15
    assert all(0 <= weight <= 5 for weight in weights.values())


def test_weights_count_choices_and_skip_blank_pairs() -> None:
    assert tlx.weights_from(["mental", None, "mental", "effort"]) == {
        "mental": 2,
        "physical": 0,
        "temporal": 0,
        "performance": 0,
        "effort": 1,
        "frustration": 0,
    }
    with pytest.raises(ValueError, match="unknown"):
        tlx.weights_from(["boredom"])


@given(ratings_strategy)
def test_raw_score_is_the_mean_of_the_six(ratings: dict[str, int]) -> None:
    assert tlx.raw_score(ratings) == float(Fraction(sum(ratings.values()), 6))


@given(ratings_strategy, st.integers(min_value=0, max_value=10_000), sides_strategy)
def test_weighted_score_is_the_sum_of_rating_times_weight_over_15(
    ratings: dict[str, int], seed: int, take_left: list[bool]
) -> None:
    weights = tlx.weights_from(chosen_by(seed, take_left))
    manual = Fraction(sum(ratings[key] * weights[key] for key in SCALE_KEYS), 15)
    score = tlx.weighted_score(ratings, weights)
    assert score == float(manual)
    assert 0 <= score <= 100


def test_scores_need_every_answer() -> None:
    ratings: dict[str, int | None] = dict.fromkeys(SCALE_KEYS, 50)
    full = {"mental": 5, "physical": 0, "temporal": 4, "performance": 2, "effort": 3, "frustration": 1}
    assert tlx.raw_score(ratings) == 50.0
    assert tlx.weighted_score(ratings, full) == 50.0
    ratings["effort"] = None
    assert tlx.raw_score(ratings) is None
    assert tlx.weighted_score(ratings, full) is None
    assert tlx.raw_score({}) is None
    assert tlx.weighted_score(dict.fromkeys(SCALE_KEYS, 50), full | {"mental": 4}) is None


def test_impossible_weights_are_refused() -> None:
    ratings = dict.fromkeys(SCALE_KEYS, 50)
    with pytest.raises(ValueError):
        tlx.weighted_score(ratings, {"mental": 6})
    with pytest.raises(ValueError):
        tlx.weighted_score(ratings, {"boredom": 1})


def test_a_blank_rating_is_none_never_zero() -> None:
    assert tlx.parse_rating(None) is None
    assert tlx.parse_rating("") is None
    assert tlx.parse_rating("  ") is None
    assert tlx.parse_rating("0") == 0
    assert tlx.parse_rating("100") == 100


@pytest.mark.parametrize("raw", ["7", "101", "-5", "105", "50.0", "05", " 50", "abc", "1e1"])
def test_a_rating_off_the_ticks_is_refused(raw: str) -> None:
    with pytest.raises(ValueError):
        tlx.parse_rating(raw)


def test_the_form_keeps_blanks_as_none() -> None:
    answers = tlx.parse_form({"tlx_mental": "0", "tlx_effort": "", "csrf_token": "x"}, weighted=False, seed=1)
    assert answers.ratings == {
        "mental": 0,
        "physical": None,
        "temporal": None,
        "performance": None,
        "effort": None,
        "frustration": None,
    }
    assert answers.choices == ()


def test_the_form_names_every_wrong_field() -> None:
    pairs = tlx.pairs_in_order(3)
    left, right = pairs[0]
    outsider = next(key for key in SCALE_KEYS if key not in pairs[1])
    form = {
        "tlx_mental": "7",
        "tlx_physical": "55",
        "tlx_bogus": "50",
        "pair_0": left,
        "pair_1": outsider,
        "pair_2": "banana",
        "pair_15": right,
    }
    with pytest.raises(FormErrors) as caught:
        tlx.parse_form(form, weighted=True, seed=3)
    assert set(caught.value.errors) == {"tlx_mental", "tlx_bogus", "pair_1", "pair_2", "pair_15"}
    assert all(message and "Traceback" not in message for message in caught.value.errors.values())


def test_pairs_posted_to_an_unweighted_tlx_are_refused() -> None:
    with pytest.raises(FormErrors) as caught:
        tlx.parse_form({"pair_0": "mental"}, weighted=False, seed=3)
    assert set(caught.value.errors) == {"pair_0"}


def test_the_form_keeps_every_pair_with_its_position() -> None:
    pairs = tlx.pairs_in_order(9)
    form = {f"pair_{i}": pair[i % 2] for i, pair in enumerate(pairs) if i != 4}
    answers = tlx.parse_form(form, weighted=True, seed=9)
    assert [(c.position, c.left, c.right) for c in answers.choices] == [
        (i, left, right) for i, (left, right) in enumerate(pairs)
    ]
    assert [c.chosen for c in answers.choices] == [None if i == 4 else p[i % 2] for i, p in enumerate(pairs)]

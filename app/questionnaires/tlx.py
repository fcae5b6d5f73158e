"""The NASA-TLX: its six scales, the 21-tick lines, the 15 pairwise comparisons and both scores."""

from __future__ import annotations

import itertools
import random
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from app.core.errors import FormErrors
from app.questionnaires.schemas import PairChoice, TlxAnswers


@dataclass(frozen=True)
class Scale:
    """One TLX scale as the participant sees it."""

    key: str
    title: str
    question: str
    left: str
    right: str


SCALES: tuple[Scale, ...] = (
    Scale("mental", "Mental Demand", "How mentally demanding was the task?", "Very Low", "Very High"),
    Scale("physical", "Physical Demand", "How physically demanding was the task?", "Very Low", "Very High"),
    Scale(
        "temporal",
        "Temporal Demand",
        "How hurried or rushed was the pace of the task?",
        "Very Low",
        "Very High",
    ),
    Scale(
        "performance",
        "Performance",
        "How successful were you in accomplishing what you were asked to do?",
        "Perfect",
        "Failure",
    ),
    Scale(
        "effort",
        "Effort",
        "How hard did you have to work to accomplish your level of performance?",
        "Very Low",
        "Very High",
    ),
    Scale(
        "frustration",
        "Frustration",
        "How insecure, discouraged, irritated, stressed, and annoyed were you?",
        "Very Low",
        "Very High",
    ),
)
SCALE_KEYS = tuple(scale.key for scale in SCALES)
SCALES_BY_KEY = {scale.key: scale for scale in SCALES}

TICKS = tuple(range(0, 101, 5))
"""The 21 ratings a line offers, left to right."""
WIDGET = "ticks-21-v1"
"""The widget stored with each response: 21 radio ticks, no default, numbers hidden."""
PAIR_COUNT = 15
MAX_WEIGHT = len(SCALES) - 1
"""A scale is in five pairs, so it can be chosen at most five times."""
_TICK_VALUES = {str(tick): tick for tick in TICKS}

RATING_PREFIX = "tlx_"
PAIR_PREFIX = "pair_"


def rating_field(key: str) -> str:
    """The form field of a scale's rating."""
    return f"{RATING_PREFIX}{key}"


def pair_field(position: int) -> str:
    """The form field of the pair shown at position (from 0)."""
    return f"{PAIR_PREFIX}{position}"


def pairs_in_order(seed: int) -> list[tuple[str, str]]:
    """All 15 pairs of scales, shuffled and each randomly sided, the same for the same seed."""
    rng = random.Random(seed)
    pairs = list(itertools.combinations(SCALE_KEYS, 2))
    rng.shuffle(pairs)
    return [(a, b) if rng.random() < 0.5 else (b, a) for a, b in pairs]


def weights_from(choices: Iterable[str | None]) -> dict[str, int]:
    """How often each scale was chosen; a skipped pair (None) counts for neither."""
    weights = dict.fromkeys(SCALE_KEYS, 0)
    for chosen in choices:
        if chosen is None:
            continue
        if chosen not in weights:
            raise ValueError(f"unknown TLX scale {chosen!r}")
        weights[chosen] += 1
    return weights


def _complete(ratings: Mapping[str, int | None]) -> list[int] | None:
    """The six ratings in scale order, or None if any is missing."""
    values = [ratings.get(key) for key in SCALE_KEYS]
    return None if any(value is None for value in values) else [v for v in values if v is not None]


def raw_score(ratings: Mapping[str, int | None]) -> float | None:
    """The raw TLX: the mean of the six ratings; None unless all six were given."""
    values = _complete(ratings)
    return None if values is None else sum(values) / len(SCALE_KEYS)


def weighted_score(ratings: Mapping[str, int | None], weights: Mapping[str, int]) -> float | None:
    """sum(rating x weight) / 15; None unless all six ratings and all 15 choices were given."""
    for key, weight in weights.items():
        if key not in SCALES_BY_KEY or not 0 <= weight <= MAX_WEIGHT:
            raise ValueError(f"impossible TLX weight {key!r}: {weight!r}")
    values = _complete(ratings)
    if values is None or sum(weights.values()) != PAIR_COUNT:
        return None
    total = sum(value * weights.get(key, 0) for key, value in zip(SCALE_KEYS, values, strict=True))
    return total / PAIR_COUNT


def parse_rating(raw: str | None) -> int | None:
    """A posted rating: None when blank, else one of TICKS exactly as the page sends it."""
    if raw is None or not raw.strip():
        return None
    if raw not in _TICK_VALUES:
        raise ValueError(f"not a tick: {raw!r}")
    return _TICK_VALUES[raw]


def parse_choice(raw: str | None, pair: tuple[str, str]) -> str | None:
    """A posted pair choice: None when blank, else one of the pair's two scale keys."""
    if raw is None or not raw.strip():
        return None
    if raw not in pair:
        raise ValueError(f"{raw!r} is not in the pair {pair}")
    return raw


RATING_ERROR = "Please choose one of the marks on the line, or leave the scale blank."
CHOICE_ERROR = "Please choose one of the two, or leave the pair blank."
UNKNOWN_ERROR = "This answer is not part of the questionnaire."


def parse_form(form: Mapping[str, str], weighted: bool, seed: int) -> TlxAnswers:
    """The posted TLX page checked on the server; FormErrors names every field that is wrong."""
    errors: dict[str, str] = {}
    ratings: dict[str, int | None] = {}
    for key in SCALE_KEYS:
        try:
            ratings[key] = parse_rating(form.get(rating_field(key)))
        except ValueError:
            errors[rating_field(key)] = RATING_ERROR
    choices: list[PairChoice] = []
    pairs = pairs_in_order(seed) if weighted else []
    for position, pair in enumerate(pairs):
        try:
            chosen = parse_choice(form.get(pair_field(position)), pair)
        except ValueError:
            errors[pair_field(position)] = CHOICE_ERROR
            chosen = None
        choices.append(PairChoice(position, pair[0], pair[1], chosen))
    expected = {rating_field(key) for key in SCALE_KEYS} | {pair_field(i) for i in range(len(pairs))}
    for name in form:
        if name.startswith((RATING_PREFIX, PAIR_PREFIX)) and name not in expected:
            errors[name] = UNKNOWN_ERROR
    if errors:
        raise FormErrors(errors)
    return TlxAnswers(ratings=ratings, choices=tuple(choices))

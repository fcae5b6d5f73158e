"""The demographic questions' answers as the form sends them, and their checks."""

from __future__ import annotations

import re
from collections.abc import Mapping

DEGREES = (
    "high school",
    "bachelor's student",
    "bachelor's degree",
    "master's student",
    "master's degree",
    "doctoral student",
    "doctorate",
    "other",
)
GENDERS = ("female", "male", "non-binary", "another", "prefer not to say")
RL_EXPERIENCE = ("none", "heard of it", "took a course", "used it in a project", "research in RL")
CHOICES = {"gender": GENDERS, "degree": DEGREES, "rl_experience": RL_EXPERIENCE}
AGE_RANGE = range(16, 121)
AGE = re.compile(r"[0-9]{1,3}")
"""Whole years in ASCII digits (str.isdigit also takes "²", which int() refuses)."""


def parse_demographics(form: Mapping[str, str], asked: list[str]) -> tuple[dict[str, object], dict[str, str]]:
    """The answers by field (None when blank) and the problems by field."""
    answers: dict[str, object] = {}
    errors: dict[str, str] = {}
    for name in asked:
        value = (form.get(name) or "").strip()
        if not value:
            answers[name] = None
        elif name == "age":
            if not AGE.fullmatch(value) or int(value) not in AGE_RANGE:
                errors[name] = (
                    f"Give your age in whole years ({AGE_RANGE[0]}-{AGE_RANGE[-1]}), or leave it blank."
                )
            else:
                answers[name] = int(value)
        elif name in CHOICES and value not in CHOICES[name]:
            errors[name] = "Choose one of the options, or leave it blank."
        else:
            answers[name] = value[:255]
    return answers, errors

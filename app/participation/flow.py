"""The study flow as data: which page follows which, and the balanced condition orders.

A participant passes consent and demographics once, then, for each session, the tutorial,
the editor, the TLX and (when the study has items) the Likert page; between sessions they
wait on a page saying when the next one opens; after the last one they are done.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

ONCE = ("consent", "demographics")
PER_SESSION = ("tutorial", "editor", "tlx", "likert")
WAIT = "wait"
DONE = "done"
WITHDRAWN = "withdrawn"
TITLES = {
    "consent": "Consent",
    "demographics": "About you",
    "tutorial": "Tutorial",
    "editor": "Editor",
    "tlx": "Workload",
    "likert": "Questionnaire",
    "wait": "Next session",
    "done": "Thank you",
    "withdrawn": "Withdrawn",
}


def page_after(page: str, has_likert: bool, last_session: bool) -> str:
    """The page that follows ``page`` once it is submitted."""
    if page == "consent":
        return "demographics"
    if page == "demographics":
        return WAIT
    if page == "tutorial":
        return "editor"
    if page == "editor":
        return "tlx"
    if page == "tlx" and has_likert:
        return "likert"
    if page in ("tlx", "likert"):
        return DONE if last_session else WAIT
    raise ValueError(f"the page {page!r} has no submit")


def condition_orders(conditions: Sequence[str], scheme: str) -> list[tuple[str, ...]]:
    """Every order a participant may get: all permutations, or the rows of a Latin square.

    The Latin square is Williams's design: each condition comes in each position equally
    often and, for an even number of conditions, follows every other one equally often.
    """
    if scheme == "permutations":
        return list(itertools.permutations(conditions))
    if scheme == "latin_square":
        return williams_square(list(conditions))
    raise ValueError(f"unknown order scheme {scheme!r}")


def williams_square(conditions: list[str]) -> list[tuple[str, ...]]:
    """The rows of a Williams Latin square (doubled, mirrored, for an odd number of conditions)."""
    n = len(conditions)
    first = [0]
    for step in range(1, n):
        first.append((step + 1) // 2 if step % 2 else n - step // 2)
    rows = [tuple(conditions[(value + shift) % n] for value in first) for shift in range(n)]
    if n % 2:
        rows += [tuple(reversed(row)) for row in rows]
    return rows

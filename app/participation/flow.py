"""The study flow as one table: the pages in order, what each shows and does, and when a study uses it.

A participant passes the ONCE pages (consent, demographics, their own order where the study lets
them choose it) before the first session. Every
session starts on the wait page, left when the session opens, and goes through the SESSION
pages (tutorial, editor, TLX, Likert); after the last session come the END pages (debrief,
thank you). A page the study does not use is skipped: the TLX when switched off, the Likert
page without items, the debrief without a text. The withdrawn page stands aside: only
withdrawing leads there. The participant row stores the page they are on; service.advance
moves them along this table. The balanced condition orders are here too.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum

from app.editor.page import show_editor
from app.models import Page
from app.participation import pages
from app.participation.pages import Show, Submit
from app.studies.schemas import StudyFile


class Scope(StrEnum):
    """Where a page stands in the study."""

    ONCE = "once"
    """Before the first session."""
    BETWEEN = "between"
    """Before every session, until it opens; its visits belong to no session."""
    SESSION = "session"
    """In every session; its visits belong to the session."""
    END = "end"
    """After the last session."""
    ASIDE = "aside"
    """Outside the order: reached only by withdrawing."""


def always(study: StudyFile) -> bool:
    """Every study shows the page."""
    return True


def asks_tlx(study: StudyFile) -> bool:
    """The study asks the TLX (its ``[tlx] enabled``)."""
    return study.tlx.enabled


def asks_likert(study: StudyFile) -> bool:
    """The study has Likert items."""
    return bool(study.likert.items)


def chooses_order(study: StudyFile) -> bool:
    """Participants put their conditions in their own order (``[sessions] order = "chosen"``)."""
    return study.sessions.order == "chosen"


def has_debrief(study: StudyFile) -> bool:
    """The study has a debriefing text."""
    return study.debrief is not None


@dataclass(frozen=True)
class Step:
    """A row of the flow: a page, where it stands, what it shows, what submitting it does, when it is used."""

    page: Page
    scope: Scope
    show: Show
    submit: Submit | None = None
    """None: the page has no form; time, or the page's own API, moves the participant on."""
    shown: Callable[[StudyFile], bool] = always


STEPS = (
    Step(Page.CONSENT, Scope.ONCE, pages.show_consent, pages.submit_consent),
    Step(Page.DEMOGRAPHICS, Scope.ONCE, pages.show_demographics, pages.submit_demographics),
    Step(Page.ORDER, Scope.ONCE, pages.show_order, pages.submit_order, shown=chooses_order),
    # Left when the session opens (service.resolve_page), not by a form.
    Step(Page.WAIT, Scope.BETWEEN, pages.show_wait),
    Step(Page.TUTORIAL, Scope.SESSION, pages.show_tutorial, pages.submit_tutorial),
    # Left by the editor's submit call or its deadline (service.submit_session).
    Step(Page.EDITOR, Scope.SESSION, show_editor),
    Step(Page.TLX, Scope.SESSION, pages.show_tlx, pages.submit_tlx, shown=asks_tlx),
    Step(Page.LIKERT, Scope.SESSION, pages.show_likert, pages.submit_likert, shown=asks_likert),
    Step(Page.DEBRIEF, Scope.END, pages.show_debrief, pages.submit_debrief, shown=has_debrief),
    Step(Page.DONE, Scope.END, pages.show_done),
    Step(Page.WITHDRAWN, Scope.ASIDE, pages.show_withdrawn),
)
STEP = {step.page: step for step in STEPS}


def first_page(study: StudyFile) -> Page:
    """Where a newly enrolled participant starts: the first page the study shows."""
    return shown_steps(STEPS, study)[0].page


def following(page: Page, study: StudyFile, last_session: bool) -> Page:
    """The page after ``page``: the next one the study shows, round the sessions, then to the end."""
    step = STEP[page]
    later = shown_steps(STEPS[STEPS.index(step) + 1 :], study)
    if step.scope is Scope.SESSION and not last_session:
        # Another session follows: the rest of this one, then the next one's wait.
        later = [s for s in later if s.scope is Scope.SESSION] + shown_steps(STEPS, study, Scope.BETWEEN)
    if not later:
        raise ValueError(f"no page follows {page!r}")
    return later[0].page


def shown_steps(steps: Sequence[Step], study: StudyFile, scope: Scope | None = None) -> list[Step]:
    """The steps in the order the study shows them (of one scope, if given; never those aside)."""
    return [
        step
        for step in steps
        if step.scope is not Scope.ASIDE and scope in (None, step.scope) and step.shown(study)
    ]


def leaves_session(page: Page, to: Page) -> bool:
    """True when moving from ``page`` to ``to`` ends a session."""
    return STEP[page].scope is Scope.SESSION and STEP[to].scope is not Scope.SESSION


def in_session(page: Page) -> bool:
    """True for the pages whose visits belong to a session."""
    return STEP[page].scope is Scope.SESSION


def condition_orders(conditions: Sequence[str], scheme: str) -> list[tuple[str, ...]]:
    """Every order a participant may get: all permutations, or the rows of a Latin square.

    The Latin square is Williams's design: each condition comes in each position equally
    often and, for an even number of conditions, follows every other one equally often.
    """
    if scheme in ("permutations", "chosen"):
        # A chosen order starts from a balanced one: the participant may keep it.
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

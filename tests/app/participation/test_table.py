"""The flow's table: every page has its row, and the pages follow each other as the study says."""

from __future__ import annotations

import pytest

from app.models import Page
from app.participation import flow
from app.participation.flow import Scope
from app.studies.schemas import STUDIES_DIR, StudyFile, load_study_file

DEMO = load_study_file(STUDIES_DIR / "demo.toml")
TERMINAL = {Page.DONE, Page.WITHDRAWN}


def demo_with(**changes: object) -> StudyFile:
    """The demo study with some of its fields replaced."""
    return DEMO.model_copy(update=changes)


def walk(study: StudyFile) -> list[tuple[int, Page]]:
    """Every (session, page) a participant passes, from enrolment to the end."""
    session, page = 1, flow.first_page(study)
    passed = [(session, page)]
    while page not in TERMINAL:
        following = flow.following(page, study, last_session=session == study.session_count())
        if flow.leaves_session(page, following) and following == Page.WAIT:
            session += 1
        page = following
        passed.append((session, page))
    return passed


def test_every_page_has_exactly_one_row() -> None:
    assert sorted(step.page for step in flow.STEPS) == sorted(Page)
    assert set(flow.STEP) == set(Page)


def test_only_pages_that_time_or_their_own_api_leave_and_the_terminal_ones_have_no_form() -> None:
    formless = {step.page for step in flow.STEPS if step.submit is None}
    assert formless == {Page.WAIT, Page.EDITOR} | TERMINAL


def test_every_page_but_the_terminal_ones_has_a_next_page() -> None:
    for step in flow.STEPS:
        for last in (False, True):
            if step.page in TERMINAL:
                with pytest.raises(ValueError, match="no page follows"):
                    flow.following(step.page, DEMO, last)
            else:
                assert flow.following(step.page, DEMO, last) in Page


def test_enrolled_participants_start_with_their_consent() -> None:
    assert flow.first_page(DEMO) == Page.CONSENT


def test_the_demo_passes_every_page_of_both_sessions_then_its_debrief() -> None:
    session = [Page.WAIT, Page.TUTORIAL, Page.EDITOR, Page.TLX, Page.LIKERT]
    assert [page for _, page in walk(DEMO)] == [
        Page.CONSENT,
        Page.DEMOGRAPHICS,
        *session,
        *session,
        Page.DEBRIEF,
        Page.DONE,
    ]
    assert [number for number, page in walk(DEMO) if page == Page.EDITOR] == [1, 2]


def test_pages_the_study_does_not_use_are_skipped() -> None:
    bare = demo_with(
        tlx=DEMO.tlx.model_copy(update={"enabled": False}),
        likert=DEMO.likert.model_copy(update={"items": []}),
        debrief=None,
    )
    session = [Page.WAIT, Page.TUTORIAL, Page.EDITOR]
    assert [page for _, page in walk(bare)] == [
        Page.CONSENT,
        Page.DEMOGRAPHICS,
        *session,
        *session,
        Page.DONE,
    ]


def test_experiment_3_goes_from_the_editor_to_the_next_session_without_a_tlx() -> None:
    experts = load_study_file(STUDIES_DIR / "exp3-experts.toml")
    assert flow.following(Page.EDITOR, experts, last_session=False) == Page.WAIT
    assert flow.following(Page.EDITOR, experts, last_session=True) == Page.DONE
    assert Page.TLX not in [page for _, page in walk(experts)]


def test_a_session_ends_when_the_flow_leaves_its_pages() -> None:
    assert flow.leaves_session(Page.LIKERT, Page.WAIT) and flow.leaves_session(Page.EDITOR, Page.DEBRIEF)
    assert not flow.leaves_session(Page.DEMOGRAPHICS, Page.WAIT)
    assert not flow.leaves_session(Page.WAIT, Page.TUTORIAL)
    assert {step.page for step in flow.STEPS if step.scope is Scope.SESSION} == {
        Page.TUTORIAL,
        Page.EDITOR,
        Page.TLX,
        Page.LIKERT,
    }

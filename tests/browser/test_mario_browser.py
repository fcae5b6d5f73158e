"""A Mario participant in headless Chromium: the tutorial's pictures, a run whose curve grows
point by point beside the baseline, and a replay of the trained agent on the canvas.

The platform runs for real: uvicorn serving the app, a sandboxed `sasslab worker`, SQLite.
"""

from __future__ import annotations

import time

import pytest

from tests.browser.conftest import Server
from tests.browser.test_participant_browser import RUN_POINTS
from tests.browser.test_researcher_browser import take_screenshot
from tests.fixtures.cluster import Cluster
from tests.fixtures.submissions import good_source
from tests.fixtures.web import enrol_committed, load_bundled

pytestmark = [pytest.mark.integration, pytest.mark.db, pytest.mark.sandbox, pytest.mark.browser]
POINTS = 75
"""The participant test's points: 7,500 games in batches of 100."""


def test_a_mario_session_in_the_browser(platform: tuple[Cluster, Server], browser: object) -> None:
    group, server = platform
    with group.sessions() as db:
        cohort = enrol_committed(db, load_bundled(db, "exp2-pursuit"), 2)
    enrolled = next(e for e in cohort if e.participant.group_key == "mario")
    condition = enrolled.participant.condition_order[0]
    page = browser.new_page()  # type: ignore[attr-defined]
    page.set_default_timeout(30_000)

    page.goto(f"{server.url}/join/{enrolled.token}")
    page.check("#agree")
    page.click("main button[type=submit]")
    page.wait_for_url("**/s/demographics")
    page.click("main button[type=submit]")
    page.wait_for_url("**/s/tutorial")
    assert "Mario" in (page.text_content("main h1") or "")
    assert page.locator(".tutorial-picture svg").count() == 4, "the level, the rings, the obstacles, the keys"
    assert page.locator(".tutorial-picture svg g.piece.mario").count() == 4
    page.locator(".tutorial-picture").nth(1).scroll_into_view_if_needed()
    take_screenshot(page, "mario-tutorial.png")
    page.click("#start-session")
    page.wait_for_url("**/s/editor")

    page.wait_for_selector(".CodeMirror")
    template = page.evaluate("() => document.querySelector('.CodeMirror').CodeMirror.getValue()")
    assert "app.rl.domains.mario.helpers" in template, "the Mario template"
    set_code = "source => document.querySelector('.CodeMirror').CodeMirror.setValue(source)"
    page.evaluate(set_code, good_source("mario", condition))
    page.click("#run-button")
    seen: set[int] = set()
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        counts = page.evaluate(RUN_POINTS)
        seen.update(counts)
        if counts and max(counts) >= POINTS:
            break
        page.wait_for_timeout(40)
    assert max(seen) == POINTS, f"the run's points: {sorted(seen)[-5:]}"
    assert any(0 < n < POINTS for n in seen), "the points came as the run went"
    baseline = page.evaluate(
        "() => Array.from(document.getElementById('plot').data)"
        ".filter(t => !String(t.name).startsWith('run #')).map(t => t.x.length)"
    )
    assert POINTS in baseline, "the baseline's curve is drawn beside it"
    take_screenshot(page, "mario-editor.png")

    page.wait_for_function("() => !document.getElementById('watch-button').disabled")
    page.click("#watch-button")
    page.wait_for_selector("#replay-dialog[open] canvas")
    assert (page.text_content("#replay-dialog .replay-counter") or "").startswith("Tick 0 of ")
    assert "bonus points" in (page.text_content("#replay-dialog .replay-outcome") or "")
    page.locator("#replay-dialog button", has_text="Forward").first.click()
    assert (page.text_content("#replay-dialog .replay-counter") or "").startswith("Tick 1 of ")
    assert "Action:" in (page.text_content("#replay-dialog .replay-move") or "")
    later = "s => { s.value = String(Math.min(300, s.max)); s.dispatchEvent(new Event('input')); }"
    page.eval_on_selector("#replay-dialog .replay-slider", later)
    counter = page.text_content("#replay-dialog .replay-counter") or ""
    assert counter.startswith("Tick ") and not counter.startswith("Tick 1 of"), counter
    take_screenshot(page, "mario-replay.png")
    page.click("#replay-close")

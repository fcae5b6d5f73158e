"""A participant in headless Chromium: intake, the editor, a live run, reload, replay, submit, questionnaires.

The platform runs for real: uvicorn serving the app, a sandboxed `sasslab worker`, SQLite.
Chromium is Debian's (/usr/bin/chromium), driven by Playwright; no browser is downloaded.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from sqlalchemy import select

from app.models import LikertAnswer, TlxResponse
from tests.browser.conftest import Server
from tests.fixtures.cluster import Cluster
from tests.fixtures.web import enrol_committed, load_bundled

pytestmark = [pytest.mark.integration, pytest.mark.db, pytest.mark.sandbox, pytest.mark.browser]
REFERENCE = Path(__file__).resolve().parents[2] / "study_assets" / "reference" / "pursuit"
SCALES = ("mental", "physical", "temporal", "performance", "effort", "frustration")
RUN_POINTS = """() => Array.from(document.getElementById('plot').data || [])
  .filter(t => String(t.name).startsWith('run #')).map(t => t.x.length)"""


def remaining_seconds(countdown: str) -> int:
    """ "mm:ss" (or "h:mm:ss") in seconds."""
    total = 0
    for part in countdown.strip().split(":"):
        total = total * 60 + int(part)
    return total


def test_a_participant_in_the_browser(platform: tuple[Cluster, Server], browser: object) -> None:
    group, server = platform
    with group.sessions() as db:
        cohort = enrol_committed(db, load_bundled(db, "exp2-pursuit"), 12)
    enrolled = next(
        e for e in cohort if e.participant.group_key == "pursuit" and e.participant.condition_order[0] == "QR"
    )
    page = browser.new_page()  # type: ignore[attr-defined]
    page.set_default_timeout(30_000)

    page.goto(f"{server.url}/join/{enrolled.token}")
    page.check("#agree")
    page.click("main button[type=submit]")
    page.wait_for_url("**/s/demographics")
    page.fill("#age", "29")
    page.click("main button[type=submit]")
    page.wait_for_url("**/s/tutorial")
    assert page.locator(".tutorial-picture svg").count() >= 1, "the platform draws the domain"
    page.click("#start-session")
    page.wait_for_url("**/s/editor")

    # Type, see it saved, run, and watch the curve grow point by point.
    page.wait_for_selector(".CodeMirror")
    page.click(".CodeMirror")
    page.keyboard.press("Control+End")
    page.keyboard.type("\n# my first idea\n")
    page.wait_for_function("() => /Saved/.test(document.getElementById('save-state').textContent)")
    set_code = "source => document.querySelector('.CodeMirror').CodeMirror.setValue(source)"
    page.evaluate(set_code, "def shaping(state, action, next_state):\n    return (\n")
    page.click("#run-button")
    page.wait_for_selector(".cm-error-line")
    assert "line" in (page.text_content("#code-error") or ""), "the error names its line"
    good = (REFERENCE / "qr_toward_prey.py").read_text()
    page.evaluate(set_code, good)
    page.click("#run-button")
    seen: set[int] = set()
    timeline = []
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        counts = page.evaluate(RUN_POINTS)
        timeline.append((round(time.monotonic(), 2), counts, page.text_content("#run-status")))
        seen.update(counts)
        if counts and max(counts) >= 1000:
            break
        page.wait_for_timeout(40)
    assert max(seen) == 1000, f"the run's points: {sorted(seen)[-5:]}"
    assert any(0 < n < 1000 for n in seen), f"points came all at the end: {timeline[-40:]}"
    page.wait_for_function("() => !document.getElementById('watch-button').disabled")
    before = remaining_seconds(page.text_content("#countdown") or "0")

    # Reload: the code and the clock are as they were.
    page.reload()
    page.wait_for_selector(".CodeMirror")
    assert page.evaluate("() => document.querySelector('.CodeMirror').CodeMirror.getValue()") == good
    after = remaining_seconds(page.text_content("#countdown") or "0")
    assert 0 <= before - after <= 15 and after > 40 * 60
    assert max(page.evaluate(RUN_POINTS)) == 1000, "the earlier run is still on the plot"

    # Watch a game of the trained agent.
    page.click("#watch-button")
    page.wait_for_selector("#replay-dialog[open] canvas")
    page.locator("#replay-dialog button", has_text="Play").first.click()
    page.wait_for_timeout(500)
    page.click("#replay-close")

    # Submit, then the questionnaires.
    page.click("#submit-button")
    page.click("#submit-confirm")
    page.wait_for_url("**/s/tlx")
    for key in SCALES:
        page.check(f"input[name=tlx_{key}][value='50']", force=True)
    page.click("main button[type=submit]")
    page.wait_for_url("**/s/likert")
    page.check("input[name=likert_clarity][value='8']", force=True)
    page.click("main button[type=submit]")
    page.wait_for_url("**/s/wait")

    with group.sessions() as db:
        tlx = db.scalar(select(TlxResponse))
        assert tlx is not None and tlx.raw_score == 50
        answers = {a.item_key: a.raw_value for a in db.scalars(select(LikertAnswer)).all()}
        assert answers["clarity"] == 8 and answers["complexity"] is None

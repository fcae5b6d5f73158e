"""A participant in headless Chromium: intake, the editor, a live run, reload, replay, submit, questionnaires.

The platform runs for real: uvicorn serving the app, a sandboxed `sasslab worker`, SQLite.
Chromium is Debian's (/usr/bin/chromium), driven by Playwright; no browser is downloaded.
"""

from __future__ import annotations

import shutil
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import uvicorn
from sqlalchemy import select

from app.models import LikertAnswer, TlxResponse
from tests.fixtures.cluster import Cluster, cluster, free_port, wait_until
from tests.fixtures.web import enrol_committed, load_bundled, make_app, web_settings

playwright_api = pytest.importorskip("playwright.sync_api")
pytestmark = [pytest.mark.integration, pytest.mark.db, pytest.mark.sandbox, pytest.mark.browser]
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-sync",
    "--disable-component-update",
    "--no-first-run",
    "--disable-quic",
]
REFERENCE = Path(__file__).resolve().parents[2] / "study_assets" / "reference" / "pursuit"
SCALES = ("mental", "physical", "temporal", "performance", "effort", "frustration")
RUN_POINTS = """() => Array.from(document.getElementById('plot').data || [])
  .filter(t => String(t.name).startsWith('run #')).map(t => t.x.length)"""


class Server:
    """The web app served by uvicorn in a thread of the test."""

    def __init__(self, app: object) -> None:
        self.port = free_port()
        self.server = uvicorn.Server(
            uvicorn.Config(
                app,
                host="127.0.0.1",
                port=self.port,  # type: ignore[arg-type]
                log_level="warning",
            )
        )
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def __enter__(self) -> Server:
        self.thread.start()
        wait_until(lambda: self.server.started, 30, "uvicorn did not start")
        return self

    def __exit__(self, *_: object) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)


@pytest.fixture
def platform(
    tmp_path: Path, database_url: str, monkeypatch: pytest.MonkeyPatch
) -> Iterator[tuple[Cluster, Server]]:
    """A worker, and the web app on the same database."""
    if not Path(CHROMIUM).exists():
        pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
    with cluster(tmp_path, database_url, None, monkeypatch) as group:
        group.start_worker(concurrency=1)
        with Server(make_app(web_settings(str(tmp_path / "web")), group.sessions)) as server:
            yield group, server


@pytest.fixture
def browser() -> Iterator[object]:
    """Headless Debian Chromium."""
    with playwright_api.sync_playwright() as driver:
        chromium = driver.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield chromium
        chromium.close()


def remaining_seconds(countdown: str) -> int:
    """ "mm:ss" (or "h:mm:ss") in seconds."""
    total = 0
    for part in countdown.strip().split(":"):
        total = total * 60 + int(part)
    return total


def test_a_participant_in_the_browser(platform: tuple[Cluster, Server], browser: object) -> None:
    group, server = platform
    with group.sessions() as db:
        cohort = enrol_committed(db, load_bundled(db, "exp2-pursuit"), 6)
    enrolled = next(e for e in cohort if e.participant.condition_order[0] == "QR")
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

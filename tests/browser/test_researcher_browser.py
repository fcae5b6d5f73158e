"""A researcher in headless Chromium: sign in, load a study file picked from disk, see its
version, enrol participants as slips, withdraw one, compare two versions, and one of the
slips' links opens the study; pause, resume, submit and reopen a participant's session; the
live monitor shows a run started in a participant's browser (how soon is recorded), and the
run's page plays its trained agent's game; an expert's record (their own order, tags, the
interview, the export, deletion on request); an administrator assigns an assistant a study; the
results page draws its curves (log y, SVG and PNG) and the study's export is prepared and
downloaded."""

from __future__ import annotations

import os
import re
import time
import zipfile
from pathlib import Path
from typing import Any

import pytest

from app.models import Role
from app.researchers.service import create_researcher
from app.studies.schemas import STUDIES_DIR
from tests.browser.conftest import Server
from tests.fixtures.cluster import Cluster
from tests.fixtures.results import designed_study
from tests.fixtures.web import enrol_committed, load_bundled

pytestmark = [pytest.mark.integration, pytest.mark.db, pytest.mark.sandbox, pytest.mark.browser]


def take_screenshot(page: object, name: str) -> None:
    """The README's picture of this page, when SASSLAB_SCREENSHOTS names the folder for them."""
    folder = os.environ.get("SASSLAB_SCREENSHOTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        page.set_viewport_size({"width": 1000, "height": 700})  # type: ignore[attr-defined]
        page.screenshot(path=str(Path(folder) / name))  # type: ignore[attr-defined]


def researcher_page(
    browser: Any, server: Server, username: str = "ada", password: str = "a long password"
) -> Any:
    """A page signed in as the researcher (by default "ada"), on the overview."""
    page = browser.new_page()
    page.set_default_timeout(30_000)
    page.goto(f"{server.url}/researcher/login")
    page.fill("#username", username)
    page.fill("#password", password)
    page.click("main button[type=submit]")
    page.wait_for_url("**/researcher")
    return page


def participant_in_the_editor(browser: Any, server: Server, token: str) -> Any:
    """A page of the participant with this link, through consent and the tutorial to the editor."""
    participant = browser.new_page()
    participant.set_default_timeout(30_000)
    participant.goto(f"{server.url}/join/{token}")
    participant.check("#agree")
    participant.click("main button[type=submit]")
    participant.wait_for_url("**/s/demographics")
    participant.click("main button[type=submit]")
    participant.wait_for_url("**/s/tutorial")
    participant.click("#start-session")
    participant.wait_for_url("**/s/editor")
    return participant


def test_a_researcher_loads_a_study_and_enrols_participants(
    platform: tuple[Cluster, Server], browser: object, tmp_path: Path
) -> None:
    group, server = platform
    with group.sessions() as db:
        create_researcher(db, "ada", "a long password", Role.RESEARCHER)
        db.commit()
    page = researcher_page(browser, server)

    page.click("text=Load a study file")
    page.wait_for_url("**/researcher/studies/load")
    broken = tmp_path / "broken.toml"
    broken.write_text((STUDIES_DIR / "demo.toml").read_text().replace('slug = "demo"', 'slug = "Bad Slug"'))
    page.set_input_files("#study-file", str(broken))
    page.wait_for_function("() => document.getElementById('study').value.includes('Bad Slug')")
    page.click("main button[type=submit]")
    page.wait_for_selector("#problems")
    assert "broken.toml is not a valid study" in page.text_content("#problems")
    assert "slug" in page.text_content("#problems")

    page.set_input_files("#study-file", str(STUDIES_DIR / "demo.toml"))
    page.wait_for_function("() => !document.getElementById('study').value.includes('Bad Slug')")
    page.click("main button[type=submit]")
    page.wait_for_url("**/researcher/studies/demo?new=1")
    assert "Loaded as version 1" in page.text_content("main")
    assert page.locator("#versions tbody tr").count() == 1

    page.fill("#count", "2")
    page.click("button[value=sheet]")
    page.wait_for_selector(".slip")
    assert page.locator(".slip").count() == 2
    link = page.locator(".slip-link").nth(1).text_content()
    code = page.locator(".slip-code").nth(1).text_content()
    assert re.fullmatch(r"[A-Z0-9]{4}-[A-Z0-9]{4}", code or ""), code
    take_screenshot(page, "researcher-slips.png")

    pseudonym = page.locator(".slip .muted").first.text_content()

    # Withdraw one of them with a reason, then load a changed file and compare the versions.
    page.goto(f"{server.url}/researcher/studies/demo")
    page.fill(f"#{pseudonym} input[name=reason]", "asked to stop")
    page.click(f"#{pseudonym} button[type=submit]")
    page.wait_for_selector("text=is withdrawn")
    assert "withdrawn" in page.text_content(f"#{pseudonym}")
    changed = tmp_path / "demo.toml"
    changed.write_text((STUDIES_DIR / "demo.toml").read_text().replace('title = "', 'title = "New: ', 1))
    page.goto(f"{server.url}/researcher/studies/load")
    page.set_input_files("#study-file", str(changed))
    page.wait_for_function("() => document.getElementById('study').value.includes('New: ')")
    page.click("main button[type=submit]")
    page.wait_for_url("**/researcher/studies/demo?new=2")
    page.click("text=Compare")
    page.wait_for_selector("#diff")
    assert "New: " in page.text_content(".diff-add")

    assert link is not None and link.startswith("http://testserver/join/")
    participant = browser.new_page()  # type: ignore[attr-defined]
    # The links follow the configured address (SASSLAB_BASE_URL); the test serves on another.
    participant.goto(link.replace("http://testserver", server.url))
    participant.wait_for_url("**/s/consent")
    assert code in participant.text_content("main")


def test_a_researcher_pauses_and_submits_a_participants_session(
    platform: tuple[Cluster, Server], browser: object
) -> None:
    group, server = platform
    with group.sessions() as db:
        create_researcher(db, "ada", "a long password", Role.RESEARCHER)
        enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
        number = enrolled.participant.id
    participant = participant_in_the_editor(browser, server, enrolled.token)

    page = researcher_page(browser, server)
    page.goto(f"{server.url}/researcher/studies/demo")
    page.click(f"#P{number:04d} a")
    page.wait_for_url(f"**/participants/{number}")
    assert "editing" in page.text_content("#session-1 .session-status")
    page.fill("#session-1 input[aria-label='Reason to pause']", "fire alarm")
    page.click("text=Pause the clock")
    page.wait_for_selector("#session-1 .paused")
    take_screenshot(page, "researcher-participant.png")
    page.fill("#session-1 input[aria-label='Reason to resume']", "back")
    page.click("text=Resume the clock")
    page.wait_for_selector("text=Pause the clock")
    page.fill("#session-1 input[aria-label='Reason to submit now']", "had to leave")
    page.click("text=Submit the last saved code now")
    page.wait_for_selector("#done")
    assert "submitted" in page.text_content("#session-1 .session-status")

    participant.reload()
    participant.wait_for_url("**/s/tlx")

    # The deadline took the code too early (say): reopen the session for ten more minutes.
    page.fill("#session-1 input[aria-label='Minutes on the reopened clock']", "10")
    page.fill("#session-1 input[aria-label='Reason to reopen']", "submitted by mistake")
    page.click("text=Reopen the session")
    page.wait_for_selector("text=open in the editor again")
    assert "editing" in page.text_content("#session-1 .session-status")
    participant.reload()
    participant.wait_for_url("**/s/editor")
    participant.wait_for_selector(".CodeMirror")

    # Two saved versions, then their history: compared, and stepped through.
    for idea in ("# first idea", "# second idea"):
        participant.click(".CodeMirror")
        participant.keyboard.press("Control+End")
        participant.keyboard.type(f"\n{idea}\n")
        participant.wait_for_function(
            f"() => /Saved/.test(document.getElementById('save-state').textContent)"
            f" && document.querySelector('.CodeMirror').CodeMirror.getValue().includes('{idea}')"
        )
        participant.wait_for_timeout(2500)  # the autosave after typing
    page.reload()
    page.click("#session-1 a:text('saved version')")
    page.wait_for_selector("#player")
    assert "+# second idea" in page.text_content("main")
    take_screenshot(page, "researcher-history.png")

    # The audit log: every control above, one row each, the chain whole.
    page.goto(f"{server.url}/researcher/audit")
    page.select_option("#filter-action", "reopen")
    page.click("text=Show")
    page.wait_for_selector("#audit tbody tr")
    assert page.locator("#audit tbody tr").count() == 1
    assert "submitted by mistake" in page.text_content("#audit tbody")
    assert "The chain holds" in page.text_content("#chain")


def test_the_monitor_shows_a_run_started_in_a_participants_browser(
    platform: tuple[Cluster, Server], browser: object, record_property: object
) -> None:
    group, server = platform
    with group.sessions() as db:
        create_researcher(db, "ada", "a long password", Role.RESEARCHER)
        enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
        pseudonym = enrolled.participant.pseudonym
    page = researcher_page(browser, server)
    page.goto(f"{server.url}/researcher/studies/demo/monitor")
    page.wait_for_selector(f"#{pseudonym}")
    assert page.text_content(f"#{pseudonym} .status") == "not started (session 1)"

    participant = participant_in_the_editor(browser, server, enrolled.token)
    participant.wait_for_selector(".CodeMirror")
    page.wait_for_function(
        f"() => document.querySelector('#{pseudonym} .status').textContent.startsWith('editing')"
    )
    clicked = time.monotonic()
    participant.click("#run-button")
    page.wait_for_function(f"() => document.querySelector('#{pseudonym} .runs').textContent === '1'")
    seen_after = time.monotonic() - clicked
    record_property("monitor_run_seen_seconds", round(seen_after, 2))
    print(f"the monitor showed the run {seen_after:.2f} s after the click")
    assert page.text_content(f"#{pseudonym} .latest-run").startswith("#")
    take_screenshot(page, "researcher-monitor.png")

    # The run's own page: its code and its curve, drawn once the run has ended.
    page.wait_for_function(
        f"() => /succeeded|failed/.test(document.querySelector('#{pseudonym} .latest-run').textContent)",
        timeout=120_000,
    )
    page.click(f"#{pseudonym} a")
    page.click(".runs a")
    page.wait_for_selector("#run-plot .main-svg")
    assert page.locator("#run-code .code-line").count() > 3
    if "succeeded" in page.text_content("#run-status"):
        page.wait_for_selector("#run-replay canvas")
        take_screenshot(page, "researcher-run.png")


def test_an_experts_record_order_tags_interview_export_and_deletion(
    platform: tuple[Cluster, Server], browser: Any
) -> None:
    group, server = platform
    with group.sessions() as db:
        create_researcher(db, "ada", "a long password", Role.RESEARCHER)
        enrolled = enrol_committed(db, load_bundled(db, "exp3-experts"))[0]
        number, pseudonym = enrolled.participant.id, enrolled.participant.pseudonym
    expert = browser.new_page()
    expert.set_default_timeout(30_000)
    expert.goto(f"{server.url}/join/{enrolled.token}")
    expert.check("#agree")
    expert.click("main button[type=submit]")
    expert.wait_for_url("**/s/demographics")
    expert.click("main button[type=submit]")
    expert.wait_for_url("**/s/order")
    expert.select_option("#session_1", "QS")
    expert.select_option("#session_2", "QS")
    expert.click("main button[type=submit]")
    expert.wait_for_selector("text=is chosen twice")
    expert.select_option("#session_1", "QS")
    expert.select_option("#session_2", "QR")
    expert.select_option("#session_3", "QA")
    expert.click("main button[type=submit]")
    expert.wait_for_url("**/s/tutorial")
    assert "Similarities" in expert.text_content("main")
    expert.click("#start-session")
    expert.wait_for_url("**/s/editor")
    expert.wait_for_selector(".CodeMirror")

    page = researcher_page(browser, server)
    base = f"{server.url}/researcher/studies/exp3-experts/participants/{number}"
    page.goto(base)
    assert "QS" in page.text_content("#session-1 h2")
    page.fill("#session-1 input[aria-label='Reason to submit now']", "the expert said they were done")
    page.click("text=Submit the last saved code now")
    page.wait_for_selector("#done")
    page.fill("#session-1 input[aria-label='Tag for session 1']", "symmetry")
    page.fill("#session-1 input[aria-label='Note on the tag']", "mirrors the board")
    page.click("#tags-1 button:text('Tag')")
    page.wait_for_selector("#tags-1 .tag")
    assert page.text_content("#tags-1 .tag") == "symmetry"
    assert "min</strong> active" in page.inner_html("#session-1")
    page.fill("#interview-effort", "Most for the similarities.")
    page.click("text=Save the answers")
    page.wait_for_selector("text=The interview answers are saved.")
    assert page.input_value("#interview-effort") == "Most for the similarities."
    take_screenshot(page, "researcher-expert.png")
    exported = page.request.get(f"{server.url}/researcher/studies/exp3-experts/submissions.csv")
    assert exported.ok
    (line,) = [row for row in exported.text().splitlines() if row.startswith(f"{pseudonym},")]
    assert ",1," in line and line.endswith(",symmetry,False"), line

    page.fill(f"input[aria-label='Reason to exclude {pseudonym}']", "not an RL expert after all")
    page.click("text=Exclude from the analysis")
    page.wait_for_selector("#excluded")
    assert "not an RL expert after all" in page.text_content("#excluded")

    page.fill("input[aria-label='Reason to delete']", "asked in person, 2026-12-22")
    page.fill(f"input[aria-label='Type {pseudonym} to confirm']", pseudonym)
    page.click("text=Delete their data")
    page.wait_for_selector("#deleted")
    assert page.locator("#session-1").count() == 0
    expert.reload()
    expert.wait_for_url("**/join**")


def test_an_administrator_assigns_an_assistant_the_monitor_of_a_study(
    platform: tuple[Cluster, Server], browser: Any
) -> None:
    group, server = platform
    with group.sessions() as db:
        create_researcher(db, "root", "a long password", Role.ADMINISTRATOR)
        enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
        load_bundled(db, "exp1-soccer")
        db.commit()
    admin = researcher_page(browser, server, "root")
    admin.click("text=Accounts")
    admin.fill("#new-username", "grace")
    admin.select_option("#new-role", "assistant")
    admin.fill("#new-password", "another long password")
    admin.click("text=Add the account")
    admin.wait_for_selector("#account-grace")
    assert admin.text_content("#account-grace .role") == "assistant"
    admin.check("#account-grace input[name=study-demo]")
    admin.click("#account-grace button:text('Assign')")
    admin.wait_for_selector("text=Saved: grace")
    assert admin.is_checked("#account-grace input[name=study-demo]")
    take_screenshot(admin, "researcher-accounts.png")

    assistant = researcher_page(browser, server, "grace", "another long password")
    assert "exp1-soccer" not in assistant.text_content("main")
    assistant.click("text=Live monitor")
    assistant.wait_for_url("**/researcher/studies/demo/monitor")
    assistant.wait_for_selector(f"#{enrolled.participant.pseudonym}")
    assistant.click(f"#{enrolled.participant.pseudonym} a")
    assistant.wait_for_url(f"**/participants/{enrolled.participant.id}")
    assert "Delete their data" not in assistant.text_content("main")


def test_a_researcher_reads_the_results_and_exports_the_study(
    platform: tuple[Cluster, Server], browser: Any, tmp_path: Path
) -> None:
    group, server = platform
    with group.sessions() as db:
        create_researcher(db, "ada", "a long password", Role.RESEARCHER)
        designed_study(db)
    page = researcher_page(browser, server)
    page.goto(f"{server.url}/researcher/studies/exp2-pursuit")
    page.click("text=Results")
    page.wait_for_url("**/results")
    assert "7 participants in the analyses; 1 left out" in page.text_content("#who"), "with the Mario four"
    page.wait_for_selector("#plot-pursuit .main-svg")
    # Five curves (QA, QR, QS, QRS, the baseline), each a band and a line.
    assert page.locator("#plot-pursuit .scatterlayer .trace").count() == 10
    page.locator("#summary-pursuit").scroll_into_view_if_needed()
    take_screenshot(page, "researcher-results.png")
    page.locator("#plot-pursuit").scroll_into_view_if_needed()
    take_screenshot(page, "researcher-results-curves.png")
    page.check("input.log-y[data-plot='plot-pursuit']")
    page.wait_for_function("document.getElementById('plot-pursuit').layout.yaxis.type === 'log'")
    page.hover("#plot-pursuit")
    with page.expect_download() as svg:
        page.click("#plot-pursuit .modebar-btn[data-title='Download plot']")
    assert svg.value.suggested_filename == "exp2-pursuit-pursuit-curves.svg"
    with page.expect_download() as png:
        page.click("#plot-pursuit .modebar-btn[data-title='Download as PNG']")
    assert png.value.suggested_filename == "exp2-pursuit-pursuit-curves.png"

    page.goto(f"{server.url}/researcher/studies/exp2-pursuit")
    page.click("text=Export all data (zip)")
    page.wait_for_selector("#export-download", timeout=60_000)
    assert "Ready:" in page.text_content("#export-status")
    with page.expect_download() as zipped:
        page.click("#export-download")
    assert zipped.value.suggested_filename == "exp2-pursuit-data.zip"
    saved = tmp_path / "export.zip"
    zipped.value.save_as(saved)
    with zipfile.ZipFile(saved) as archive:
        assert {"evaluations.csv", "tlx.csv", "manifest.json"} <= set(archive.namelist())

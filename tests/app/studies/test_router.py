"""The researchers' study pages: a study file loaded from the browser (every problem at its
place, nothing stored from a bad file), its versions, and participants enrolled as slips or a
CSV whose codes and links work; assistants are refused and change nothing."""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import pytest
from fastapi import FastAPI
from sqlalchemy import Engine, func, select
from sqlalchemy.orm import Session

from app.core.db import make_session_factory
from app.models import AuditEvent, Participant, Role, Study, StudyVersion
from app.studies.schemas import STUDIES_DIR
from tests.fixtures.web import Bot, make_app, new_researcher, web_settings

pytestmark = pytest.mark.db

DEMO = (STUDIES_DIR / "demo.toml").read_text()
LINK = re.compile(r"http://testserver/join/[A-Za-z0-9_-]+")


@pytest.fixture
def app(engine: Engine, tmp_path: Path) -> FastAPI:
    return make_app(web_settings(str(tmp_path)), make_session_factory(engine))


def count(db: Session, model: type) -> int:
    db.expire_all()
    return int(db.scalar(select(func.count()).select_from(model)) or 0)


def test_a_study_file_loads_from_the_browser_once_then_as_a_new_version_when_changed(
    app: FastAPI, db: Session
) -> None:
    bot = new_researcher(app, db, Role.RESEARCHER)
    bot.open("/researcher/studies/load")
    bot.submit("/researcher/studies/load", {"study": DEMO, "filename": "demo.toml"})
    assert bot.path == "/researcher/studies/demo"
    assert "Loaded as version 1" in bot.page.text  # type: ignore[union-attr]
    bot.open("/researcher/studies/load")
    bot.submit("/researcher/studies/load", {"study": DEMO + "\n# a comment\n", "filename": "demo.toml"})
    assert "Unchanged: the file is version 1" in bot.page.text  # type: ignore[union-attr]
    changed = DEMO.replace('title = "', 'title = "Changed: ', 1)
    bot.open("/researcher/studies/load")
    bot.submit("/researcher/studies/load", {"study": changed, "filename": "demo.toml"})
    assert "Loaded as version 2" in bot.page.text  # type: ignore[union-attr]
    assert count(db, StudyVersion) == 2
    actions = db.scalars(select(AuditEvent.action).order_by(AuditEvent.id)).all()
    assert actions == ["study_loaded", "study_unchanged", "study_loaded"]


def test_a_bad_study_file_lists_every_problem_keeps_the_text_and_stores_nothing(
    app: FastAPI, db: Session
) -> None:
    bot = new_researcher(app, db, Role.ADMINISTRATOR)
    broken = DEMO.replace("[[groups]]", "[[groups]]\nbuiltin_shapin = true", 1).replace(
        'slug = "demo"', 'slug = "Not A Slug!"'
    )
    bot.open("/researcher/studies/load")
    answer = bot.submit("/researcher/studies/load", {"study": broken, "filename": "mine.toml"})
    assert answer.status_code == 400
    problems = re.findall(r"<li>(.*?)</li>", answer.text)
    assert len(problems) >= 2, problems
    assert any("slug" in problem for problem in problems)
    assert any("builtin_shapin" in problem for problem in problems)
    assert "mine.toml is not a valid study" in answer.text
    assert "builtin_shapin = true" in answer.text, "the text is kept to be fixed"
    answer = bot.submit("/researcher/studies/load", {"study": "not = [toml", "filename": "x.toml"})
    assert answer.status_code == 400 and "line 1" in answer.text
    assert count(db, Study) == count(db, AuditEvent) == 0


def test_enrolled_participants_get_slips_and_a_csv_whose_codes_and_links_sign_in(
    app: FastAPI, db: Session
) -> None:
    bot = new_researcher(app, db, Role.RESEARCHER)
    bot.submit("/researcher/studies/load", {"study": DEMO, "filename": "demo.toml"})
    sheet = bot.submit("/researcher/studies/demo/enrol", {"count": "3", "format": "sheet"})
    assert sheet.status_code == 200
    codes = re.findall(r'<strong class="slip-code">([A-Z0-9-]+)</strong>', sheet.text)
    links = LINK.findall(sheet.text)
    assert len(codes) == 3 and len(set(links)) == 3
    download = bot.submit("/researcher/studies/demo/enrol", {"count": "2", "format": "csv"})
    assert download.headers["content-type"].startswith("text/csv")
    assert "attachment" in download.headers["content-disposition"]
    rows = list(csv.DictReader(io.StringIO(download.text)))
    assert [sorted(row) for row in rows] == [["code", "group", "link", "order", "pseudonym"]] * 2
    assert count(db, Participant) == 5
    assert count(db, AuditEvent) == 1 + 5, "the load, then one row per enrolment"
    participant = Bot(app)
    participant.open(links[0])
    assert participant.path == "/s/consent"
    assert codes[0] in participant.page.text  # type: ignore[union-attr]
    by_code = Bot(app)
    by_code.open("/join")
    by_code.submit("/join", {"code": rows[1]["code"]})
    assert by_code.path == "/s/consent"
    stored = " ".join(str(v) for row in db.execute(select(Participant.__table__)).all() for v in row)
    assert not any(code in stored for code in codes), "only digests are stored"


@pytest.mark.parametrize("wrong", ["0", "501", "three", "٣", "-1", ""])
def test_an_enrolment_count_out_of_range_is_refused_and_enrols_nobody(
    app: FastAPI, db: Session, wrong: str
) -> None:
    bot = new_researcher(app, db, Role.RESEARCHER)
    bot.submit("/researcher/studies/load", {"study": DEMO, "filename": "demo.toml"})
    answer = bot.submit("/researcher/studies/demo/enrol", {"count": wrong, "format": "sheet"})
    assert answer.status_code == 400
    assert "from 1 to 500" in answer.text
    assert count(db, Participant) == 0


def test_an_assistant_may_not_load_studies_or_see_codes_and_changes_nothing(
    app: FastAPI, db: Session
) -> None:
    researcher = new_researcher(app, db, Role.RESEARCHER)
    researcher.submit("/researcher/studies/load", {"study": DEMO, "filename": "demo.toml"})
    before = count(db, AuditEvent)
    assistant = new_researcher(app, db, Role.ASSISTANT)
    assert assistant.open("/researcher/studies/load").status_code == 403
    assert assistant.open("/researcher/studies/demo").status_code == 403
    changed = DEMO.replace('title = "', 'title = "Changed: ', 1)
    assert assistant.submit("/researcher/studies/load", {"study": changed}).status_code == 403
    assert assistant.submit("/researcher/studies/demo/enrol", {"count": "2"}).status_code == 403
    assert assistant.open("/researcher/studies/demo/diff?from=1&to=1").status_code == 403
    withdrawal = assistant.submit("/researcher/studies/demo/participants/1/withdraw", {"reason": "x"})
    assert withdrawal.status_code == 403
    assert (count(db, StudyVersion), count(db, Participant), count(db, AuditEvent)) == (1, 0, before)


def test_the_study_pages_need_a_signed_in_researcher(app: FastAPI, db: Session) -> None:
    stranger = Bot(app)
    assert stranger.open("/researcher/studies/load").url.path == "/researcher/login"
    assert stranger.client.post("/researcher/studies/load", data={"study": DEMO}).status_code == 403
    assert count(db, Study) == 0


def test_two_versions_diff_as_the_lines_that_changed(app: FastAPI, db: Session) -> None:
    bot = new_researcher(app, db, Role.RESEARCHER)
    bot.submit("/researcher/studies/load", {"study": DEMO, "filename": "demo.toml"})
    changed = DEMO.replace('title = "', 'title = "Changed: ', 1)
    bot.submit("/researcher/studies/load", {"study": changed, "filename": "demo.toml"})
    page = bot.open("/researcher/studies/demo/diff?from=1&to=2")
    assert page.status_code == 200
    removed = re.findall(r'<span class="diff-remove">(.*?)</span>', page.text)
    added = re.findall(r'<span class="diff-add">(.*?)</span>', page.text)
    assert len(removed) == len(added) == 1
    assert added[0].startswith("+title = &#34;Changed: ") or added[0].startswith("+title = &quot;Changed: ")
    assert bot.open("/researcher/studies/demo/diff?from=1&to=9").status_code == 404
    assert bot.open("/researcher/studies/demo/diff?from=one&to=2").status_code == 422


def test_a_withdrawal_needs_a_reason_names_the_researcher_and_stays_in_its_study(
    app: FastAPI, db: Session
) -> None:
    bot = new_researcher(app, db, Role.RESEARCHER)
    bot.submit("/researcher/studies/load", {"study": DEMO, "filename": "demo.toml"})
    bot.submit("/researcher/studies/demo/enrol", {"count": "2", "format": "csv"})
    first, second = db.scalars(select(Participant).order_by(Participant.id)).all()
    bot.open("/researcher/studies/demo")
    refused = bot.submit(f"/researcher/studies/demo/participants/{first.id}/withdraw", {"reason": "  "})
    assert refused.status_code == 400
    assert bot.submit("/researcher/studies/other/participants/1/withdraw", {"reason": "x"}).status_code == 404
    bot.submit(f"/researcher/studies/demo/participants/{first.id}/withdraw", {"reason": "asked to stop"})
    assert bot.path == "/researcher/studies/demo"
    assert f"{first.pseudonym} is withdrawn" in bot.page.text  # type: ignore[union-attr]
    db.expire_all()
    assert first.withdrawn_at is not None and first.page == "withdrawn"
    assert second.withdrawn_at is None
    event = db.scalars(select(AuditEvent).where(AuditEvent.action == "withdraw")).one()
    assert (event.participant_id, event.reason) == (first.id, "asked to stop")
    assert event.actor.startswith("researcher:")
    assert event.detail is not None and event.detail["before"]["page"] == "consent"
    assert event.detail["before"]["withdrawn_at"] is None
    assert event.detail["after"]["page"] == "withdrawn" and event.detail["after"]["withdrawn_at"]


def test_participants_come_a_hundred_to_a_page(app: FastAPI, db: Session) -> None:
    bot = new_researcher(app, db, Role.RESEARCHER)
    bot.submit("/researcher/studies/load", {"study": DEMO, "filename": "demo.toml"})
    bot.submit("/researcher/studies/demo/enrol", {"count": "105", "format": "csv"})
    first = bot.open("/researcher/studies/demo")
    assert first.text.count('<tr id="P') == 100 and "Page 1 of 2" in first.text
    second = bot.open("/researcher/studies/demo?page=2")
    assert second.text.count('<tr id="P') == 5
    oldest = db.scalars(select(Participant).order_by(Participant.id)).first()
    assert oldest is not None and f'<tr id="{oldest.pseudonym}"' in second.text, "the oldest come last"

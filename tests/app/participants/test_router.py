"""A participant's page for researchers and its session controls: each change needs a reason,
names the researcher in the audit log, and is refused (with the page saying why) when the
session's state does not allow it; assistants are refused and change nothing."""

from __future__ import annotations

import json
import re
from datetime import timedelta
from pathlib import Path

import pytest
from fastapi import FastAPI
from sqlalchemy import Engine, select
from sqlalchemy.orm import Session

from app.core.db import make_session_factory
from app.editor.service import start_editing
from app.models import (
    AuditEvent,
    CodeSnapshot,
    Participant,
    Researcher,
    Role,
    RunStatus,
    SessionStatus,
    StudySession,
)
from app.researchers.service import assign_studies
from tests.fixtures.runs import make_batch, make_run
from tests.fixtures.web import Bot, enrol_committed, load_bundled, make_app, new_researcher, web_settings

pytestmark = pytest.mark.db


@pytest.fixture
def app(engine: Engine, tmp_path: Path) -> FastAPI:
    return make_app(web_settings(str(tmp_path)), make_session_factory(engine))


@pytest.fixture
def editing(db: Session) -> tuple[Participant, StudySession]:
    """A demo participant whose first session is open in the editor."""
    participant = enrol_committed(db, load_bundled(db, "demo"))[0].participant
    session = db.scalars(select(StudySession).where(StudySession.participant_id == participant.id)).first()
    assert session is not None
    start_editing(session)
    participant.page = "editor"
    db.commit()
    return participant, session


def control(bot: Bot, participant: Participant, action: str, **fields: str):  # type: ignore[no-untyped-def]
    bot.open(f"/researcher/studies/demo/participants/{participant.id}")
    return bot.submit(f"/researcher/studies/demo/participants/{participant.id}/sessions/1/{action}", fields)


def researcher_id(db: Session, username: str) -> int:
    return db.scalars(select(Researcher.id).where(Researcher.username == username)).one()


def audit_rows(db: Session) -> list[tuple[str, str, str | None]]:
    db.expire_all()
    rows = db.execute(select(AuditEvent.action, AuditEvent.actor, AuditEvent.reason).order_by(AuditEvent.id))
    return [tuple(row) for row in rows]  # type: ignore[misc]


def test_pause_resume_and_extend_move_the_clock_with_their_reasons(
    app: FastAPI, db: Session, editing: tuple[Participant, StudySession]
) -> None:
    participant, session = editing
    bot = new_researcher(app, db)
    deadline = session.deadline_at
    assert deadline is not None
    page = control(bot, participant, "pause", reason="fire alarm")
    assert page.status_code == 200 and "(paused)" in page.text
    refused = control(bot, participant, "pause", reason="again")
    assert refused.status_code == 409 and "Only a running clock can be paused." in refused.text
    control(bot, participant, "resume", reason="back")
    control(bot, participant, "extend", minutes="5", reason="slow queue")
    db.expire_all()
    assert session.paused_at is None and session.deadline_at is not None
    assert session.deadline_at >= deadline + timedelta(minutes=5)
    rows = audit_rows(db)
    assert [(action, reason) for action, _, reason in rows] == [
        ("pause", "fire alarm"),
        ("resume", "back"),
        ("extend", "slow queue"),
    ]
    assert {actor for _, actor, _ in rows} == {f"researcher:{researcher_id(db, 'researcher')}"}


@pytest.mark.parametrize(
    ("action", "fields", "message"),
    [
        ("pause", {"reason": "  "}, "Give a reason"),
        ("extend", {"minutes": "lots", "reason": "x"}, "Give a number of minutes"),
        ("extend", {"minutes": "601", "reason": "x"}, "at most 600 minutes"),
        ("extend", {"minutes": "nan", "reason": "x"}, "Give a number of minutes"),
        ("submit", {"reason": ""}, "Give a reason"),
    ],
)
def test_a_control_without_a_reason_or_with_bad_minutes_is_refused_and_changes_nothing(
    app: FastAPI,
    db: Session,
    editing: tuple[Participant, StudySession],
    action: str,
    fields: dict[str, str],
    message: str,
) -> None:
    participant, session = editing
    bot = new_researcher(app, db)
    deadline = session.deadline_at
    answer = control(bot, participant, action, **fields)
    assert answer.status_code == 400 and message in answer.text
    db.expire_all()
    assert (session.status, session.deadline_at, session.paused_at) == (SessionStatus.EDITING, deadline, None)
    assert audit_rows(db) == []


def test_submit_now_submits_the_last_saved_code_and_moves_the_participant_on(
    app: FastAPI, db: Session, editing: tuple[Participant, StudySession]
) -> None:
    participant, session = editing
    bot = new_researcher(app, db)
    page = control(bot, participant, "submit", reason="the participant had to leave")
    assert page.status_code == 200 and "Session 1 is submitted" in page.text
    db.expire_all()
    assert session.status == SessionStatus.SUBMITTED and session.auto_submitted
    assert session.submission is not None
    assert participant.page != "editor"
    ((action, actor, reason),) = audit_rows(db)
    assert (action, reason) == ("submit", "the participant had to leave")
    assert actor.startswith("researcher:")
    detail = db.scalars(select(AuditEvent.detail)).one()
    assert detail["before"]["status"] == "editing" and detail["before"]["submission_sha256"] is None
    assert detail["after"]["status"] == "submitted" and detail["after"]["page"] == participant.page
    assert detail["after"]["submission_sha256"] == session.submission.sha256
    again = control(bot, participant, "submit", reason="twice")
    assert again.status_code == 409 and "nothing to submit" in again.text


def test_the_page_and_controls_stay_within_their_study_and_know_their_actions(
    app: FastAPI, db: Session, editing: tuple[Participant, StudySession]
) -> None:
    participant, _ = editing
    bot = new_researcher(app, db)
    assert bot.open(f"/researcher/studies/demo/participants/{participant.id}").status_code == 200
    assert bot.open(f"/researcher/studies/exp1-soccer/participants/{participant.id}").status_code == 404
    assert bot.open("/researcher/studies/demo/participants/99999").status_code == 404
    base = f"/researcher/studies/demo/participants/{participant.id}/sessions"
    assert bot.submit(f"{base}/1/explode", {"reason": "x"}).status_code == 404
    assert bot.submit(f"{base}/7/pause", {"reason": "x"}).status_code == 404
    assert audit_rows(db) == []


def test_an_assistant_not_assigned_to_the_study_sees_nothing_of_it_and_changes_no_clock(
    app: FastAPI, db: Session, editing: tuple[Participant, StudySession]
) -> None:
    participant, session = editing
    assistant = new_researcher(app, db, Role.ASSISTANT)
    assert assistant.open(f"/researcher/studies/demo/participants/{participant.id}").status_code == 403
    assert assistant.open("/researcher/studies/demo/monitor").status_code == 403
    base = f"/researcher/studies/demo/participants/{participant.id}/sessions/1"
    for action in ("pause", "extend", "submit"):
        assert assistant.submit(f"{base}/{action}", {"reason": "x", "minutes": "5"}).status_code == 403
    db.expire_all()
    assert session.status == SessionStatus.EDITING and session.paused_at is None
    assert audit_rows(db) == []


def assign(db: Session, username: str, slug: str) -> None:
    """Assign the assistant the study, as an administrator would on the accounts page."""
    account = db.scalars(select(Researcher).where(Researcher.username == username)).one()
    assign_studies(db, account, {slug}, "cli")
    db.commit()


def test_an_assigned_assistant_controls_the_clock_but_sees_no_code_and_no_answers(
    app: FastAPI, db: Session, editing: tuple[Participant, StudySession]
) -> None:
    participant, session = editing
    run = make_run(session_id=session.id, status=RunStatus.SUCCEEDED.value, source="SECRET_CODE = 1\n")
    db.add(run)
    db.commit()
    assistant = new_researcher(app, db, Role.ASSISTANT)
    assign(db, "assistant", "demo")
    page = assistant.open(f"/researcher/studies/demo/participants/{participant.id}")
    assert page.status_code == 200 and "Pause the clock" in page.text
    assert "/runs/" not in page.text and "/history" not in page.text and "Delete their data" not in page.text
    assert "1 test run; the latest succeeded" in page.text
    assert assistant.open("/researcher/studies/demo/monitor").status_code == 200
    control(assistant, participant, "pause", reason="fire alarm")
    db.expire_all()
    assert session.paused_at is not None
    base = f"/researcher/studies/demo/participants/{participant.id}"
    assert assistant.open(f"{base}/runs/{run.id}").status_code == 403
    assert assistant.open(f"{base}/sessions/1/history").status_code == 403
    assert assistant.open("/researcher/studies/demo").status_code == 403
    assert assistant.open("/researcher/studies/exp1-soccer/monitor").status_code == 403
    assert [row[0] for row in audit_rows(db)] == ["assistant_assigned", "pause"]


def save(db: Session, session: StudySession, seq: int, source: str, reason: str = "autosave") -> int:
    digest = f"{seq:064d}"
    snapshot = CodeSnapshot(session_id=session.id, seq=seq, reason=reason, source=source, sha256=digest)
    db.add(snapshot)
    db.commit()
    return snapshot.id


def test_the_editing_history_compares_any_two_versions_and_steps_through_them(
    app: FastAPI, db: Session, editing: tuple[Participant, StudySession]
) -> None:
    participant, session = editing
    first = save(db, session, 1, "def shaping(s, a, n):\n    return 0.0\n")
    second = save(db, session, 2, "def shaping(s, a, n):\n    return 0.5\n")
    third = save(db, session, 3, "def shaping(s, a, n):\n    # closer\n    return 0.5\n", "run")
    bot = new_researcher(app, db)
    base = f"/researcher/studies/demo/participants/{participant.id}/sessions/1/history"
    whole = bot.open(base)
    assert whole.status_code == 200 and "3 saved versions" in whole.text
    assert "showing #1 (autosave) → #3 (run)" in whole.text
    assert "+    # closer" in whole.text and "-    return 0.0" in whole.text
    step = bot.open(f"{base}?from={first}&to={second}")
    assert "-    return 0.0" in step.text and "+    return 0.5" in step.text and "# closer" not in step.text
    assert f"?from={second}&amp;to={third}" in step.text, "the next change is one step on"
    other = enrol_committed(db, load_bundled(db, "demo"))[0].participant
    stranger = db.scalars(select(StudySession).where(StudySession.participant_id == other.id)).first()
    assert stranger is not None
    foreign = save(db, stranger, 1, "x = 1\n")
    assert bot.open(f"{base}?from={first}&to={foreign}").status_code == 404
    control(bot, participant, "submit", reason="time")
    submitted = bot.open(base)
    assert '<pre class="code" id="submission">' in submitted.text and "# closer" in submitted.text


def test_an_exclusion_needs_a_reason_is_audited_and_the_study_goes_on(
    app: FastAPI, db: Session, editing: tuple[Participant, StudySession]
) -> None:
    participant, session = editing
    bot = new_researcher(app, db)
    page = f"/researcher/studies/demo/participants/{participant.id}"
    bot.open(page)
    assert bot.submit(f"{page}/exclude", {"reason": " "}).status_code == 400
    bot.submit(f"{page}/exclude", {"reason": "did not follow the instructions"})
    assert "excluded from the analysis" in bot.page.text  # type: ignore[union-attr]
    db.expire_all()
    assert participant.excluded_at is not None and participant.page == "editor"
    assert session.status == SessionStatus.EDITING
    assert audit_rows(db)[-1][0::2] == ("exclude", "did not follow the instructions")
    detail = db.scalars(select(AuditEvent.detail).where(AuditEvent.action == "exclude")).one()
    assert detail["before"]["excluded_at"] is None and detail["after"]["excluded_at"] is not None
    found = bot.client.get("/researcher/studies/demo/monitor.json", params={"status": "excluded"})
    rows = found.json()["rows"]
    assert [row["pseudonym"] for row in rows] == [participant.pseudonym]


def test_a_runs_page_shows_its_code_with_the_error_line_marked_and_its_curve(
    app: FastAPI, db: Session, editing: tuple[Participant, StudySession]
) -> None:
    participant, session = editing
    source = "def shaping(s, a, n):\n    return 1 / 0\n"
    run = make_run(
        session_id=session.id,
        status=RunStatus.FAILED.value,
        source=source,
        error_kind="runtime",
        error_message="division by zero",
        error_line=2,
        error_detail="ZeroDivisionError in the child",
    )
    run.batches = [make_batch(index=i) for i in range(3)]
    db.add(run)
    db.commit()
    bot = new_researcher(app, db)
    listing = bot.open(f"/researcher/studies/demo/participants/{participant.id}")
    link = f"/researcher/studies/demo/participants/{participant.id}/runs/{run.id}"
    assert f'href="{link}"' in listing.text
    page = bot.open(link)
    assert page.status_code == 200
    assert "runtime at line 2: division by zero" in page.text
    assert "ZeroDivisionError in the child" in page.text, "researchers see the platform's detail"
    assert '<span class="code-line error-line" data-line="2">    return 1 / 0</span>' in page.text
    curve = re.search(r'<script id="run-curve" type="application/json">(.*?)</script>', page.text)
    assert curve is not None and json.loads(curve.group(1))["games"] == [100, 200, 300]
    other = enrol_committed(db, load_bundled(db, "demo"))[0].participant
    assert bot.open(f"/researcher/studies/demo/participants/{other.id}/runs/{run.id}").status_code == 404


def test_a_runs_page_plays_the_test_game_of_its_trained_agent_when_it_has_one(
    app: FastAPI, db: Session, editing: tuple[Participant, StudySession]
) -> None:
    participant, session = editing
    game = {"domain": "pursuit-v1", "frames": [{"p": [1, 2]}], "outcome": "caught", "moves": 1}
    played = make_run(session_id=session.id, status=RunStatus.SUCCEEDED.value, result={"replay": game})
    failed = make_run(session_id=session.id, status=RunStatus.FAILED.value)
    db.add_all([played, failed])
    db.commit()
    bot = new_researcher(app, db)
    base = f"/researcher/studies/demo/participants/{participant.id}/runs"
    page = bot.open(f"{base}/{played.id}")
    assert f'data-url="{base}/{played.id}/replay"' in page.text and "/static/js/replay.js" in page.text
    assert bot.client.get(f"{base}/{played.id}/replay").json() == game
    assert 'id="run-replay"' not in bot.open(f"{base}/{failed.id}").text
    missing = bot.client.get(f"{base}/{failed.id}/replay")
    assert missing.status_code == 404 and "no game to watch" in missing.text

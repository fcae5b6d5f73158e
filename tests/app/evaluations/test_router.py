"""The study's evaluations page: starting makes the evaluations (and sends their jobs), the page
shows each with its repetitions and the totals, a bad repetition count is refused, a cancel
cancels what is queued, and the report names the rule."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi import FastAPI
from sqlalchemy import Engine, func, select
from sqlalchemy.orm import Session

from app.core.db import make_session_factory
from app.editor.service import start_editing
from app.evaluations.service import evaluate_study
from app.models import AuditEvent, CodeSnapshot, Evaluation, Participant, Run, RunStatus, StudySession
from app.runs.service import fan_out
from app.sessions.service import change_session
from tests.fixtures.web import enrol_committed, load_bundled, make_app, new_researcher, web_settings

pytestmark = pytest.mark.db


@pytest.fixture
def app(engine: Engine, tmp_path: Path) -> FastAPI:
    return make_app(web_settings(str(tmp_path)), make_session_factory(engine))


@pytest.fixture
def submitted(db: Session) -> Participant:
    """An Experiment 1 participant who submitted both sessions."""
    participant = enrol_committed(db, load_bundled(db, "exp1-soccer"))[0].participant
    for session in db.scalars(select(StudySession).where(StudySession.participant_id == participant.id)):
        start_editing(session)
        participant.session_number, participant.page = session.number, "editor"
        source = (
            "def abstract(state):\n    return 0\n"
            if session.condition == "QA"
            else "def similar(s, a):\n    return []\n"
        )
        db.add(CodeSnapshot(session_id=session.id, seq=1, reason="autosave", source=source, sha256="e" * 64))
        db.flush()
        change_session(db, participant, session, "submit", "test", "done")
    db.commit()
    return participant


def test_starting_makes_one_evaluation_per_agent_and_the_page_follows_them(
    app: FastAPI, db: Session, submitted: Participant
) -> None:
    bot = new_researcher(app, db)
    page = "/researcher/studies/exp1-soccer/evaluations"
    assert "Nothing is evaluated yet" in bot.open(page).text
    refused = bot.submit(page, {"repetitions": "0"})
    assert refused.status_code == 400 and "from 1 to 1000" in refused.text
    assert db.scalar(select(func.count()).select_from(Evaluation)) == 0
    started = bot.submit(page, {"repetitions": "3"})
    assert started.status_code == 200 and "3 new, 0 resumed, 0 kept, 0 skipped" in started.text
    db.expire_all()
    evaluations = db.scalars(select(Evaluation).order_by(Evaluation.id)).all()
    assert [(e.agent, e.participant_id, e.repetitions) for e in evaluations] == [
        ("Q", None, 3),
        ("QA", submitted.id, 3),
        ("QS", submitted.id, 3),
    ]
    for evaluation in evaluations:
        fan_out(db, evaluation.id)
    db.commit()
    shown = bot.open(page).text
    assert "0 done, 0 running, 9 queued, 0 failed" in shown and 'http-equiv="refresh"' in shown
    assert bot.submit(page, {"repetitions": "3"}).status_code == 200
    assert "0 new, 0 resumed, 3 kept" in bot.page.text  # type: ignore[union-attr]
    bot.submit(f"{page}/cancel", {})
    assert "9 repetitions cancelled" in bot.page.text  # type: ignore[union-attr]
    db.expire_all()
    assert {run.status for run in db.scalars(select(Run))} == {RunStatus.CANCELLED}
    actions = db.scalars(
        select(AuditEvent.action).where(AuditEvent.action.like("%evaluat%")).order_by(AuditEvent.id)
    ).all()
    assert actions == ["evaluate_study", "evaluate_study", "cancel_evaluations"]
    report = bot.client.get(f"{page}/report.json").json()
    assert [record["condition"] for record in report] == ["QA", "QS"]
    assert all("within one standard error" in record["rule"] for record in report)


def test_evaluating_again_grows_an_evaluation_and_makes_its_failed_repetitions_again(
    db: Session, submitted: Participant
) -> None:
    evaluate_study(db, "exp1-soccer", "test", 2)
    db.commit()
    qa = db.scalars(select(Evaluation).where(Evaluation.agent == "QA")).one()
    fan_out(db, qa.id)
    runs = db.scalars(select(Run).where(Run.evaluation_id == qa.id).order_by(Run.repetition)).all()
    runs[0].status, runs[1].status = RunStatus.SUCCEEDED.value, RunStatus.FAILED.value
    qa.status = "failed"
    db.commit()
    launch = evaluate_study(db, "exp1-soccer", "test", 4)
    db.commit()
    assert (launch.created, launch.resumed) == (0, 3)
    db.refresh(qa)
    assert qa.status == "running" and qa.repetitions == 4 and (qa.result or {})["retries"] == 1
    fan_out(db, qa.id)
    statuses = db.execute(select(Run.repetition, Run.status).where(Run.evaluation_id == qa.id)).all()
    assert sorted(statuses) == [(0, "succeeded"), (1, "queued"), (2, "queued"), (3, "queued")]


def test_only_researchers_start_or_cancel_evaluations(
    app: FastAPI, db: Session, submitted: Participant
) -> None:
    from app.models import Role

    assistant = new_researcher(app, db, Role.ASSISTANT)
    assert assistant.open("/researcher/studies/exp1-soccer/evaluations").status_code == 403
    assert db.scalar(select(func.count()).select_from(Evaluation)) == 0

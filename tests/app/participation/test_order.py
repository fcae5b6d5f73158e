"""Participants who choose their own order (``[sessions] order = "chosen"``): the page offers
the balanced order assigned, a permutation of their conditions is taken, anything else is
refused at its field with the choice kept, and the sessions follow the order chosen."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi import FastAPI
from sqlalchemy import Engine, select
from sqlalchemy.orm import Session

from app.core.db import make_session_factory
from app.models import AuditEvent, Participant, StudySession
from tests.fixtures.web import Bot, enrol_committed, load_bundled, make_app, web_settings

pytestmark = pytest.mark.db


@pytest.fixture
def app(engine: Engine, tmp_path: Path) -> FastAPI:
    return make_app(web_settings(str(tmp_path)), make_session_factory(engine))


def on_the_order_page(app: FastAPI, db: Session) -> tuple[Bot, Participant]:
    enrolled = enrol_committed(db, load_bundled(db, "exp3-experts"))[0]
    bot = Bot(app)
    bot.open(f"/join/{enrolled.token}")
    bot.submit("/s/consent", {"agree": "yes"})
    bot.submit("/s/demographics", {})
    assert bot.path == "/s/order"
    return bot, enrolled.participant


def conditions_of(db: Session, participant: Participant) -> list[str]:
    db.expire_all()
    query = select(StudySession.condition).where(StudySession.participant_id == participant.id)
    return list(db.scalars(query.order_by(StudySession.number)))


def test_the_order_chosen_plans_the_sessions(app: FastAPI, db: Session) -> None:
    bot, participant = on_the_order_page(app, db)
    offered = bot.order_offered()
    assert sorted(offered.values()) == ["QA", "QR", "QS"]
    assert list(offered.values()) == conditions_of(db, participant), "the balanced order is offered"
    offered_order = list(offered.values())
    mine = offered_order[1:] + offered_order[:1]  # another order than the one offered
    bot.submit("/s/order", {f"session_{n}": condition for n, condition in enumerate(mine, 1)})
    assert bot.path == "/s/tutorial"
    assert conditions_of(db, participant) == mine
    assert db.get_one(Participant, participant.id).condition_order == mine
    (event,) = db.scalars(select(AuditEvent).where(AuditEvent.action == "choose_order"))
    assert event.detail == {"before": offered_order, "after": mine}
    titles = {"QA": "Abstraction", "QR": "Reward shaping", "QS": "Similarities"}
    assert titles[mine[0]] in bot.page.text  # type: ignore[union-attr]


def test_keeping_the_order_offered_changes_nothing(app: FastAPI, db: Session) -> None:
    bot, participant = on_the_order_page(app, db)
    offered = bot.order_offered()
    bot.submit("/s/order", offered)
    assert bot.path == "/s/tutorial" and conditions_of(db, participant) == list(offered.values())
    assert db.scalars(select(AuditEvent).where(AuditEvent.action == "choose_order")).first() is None


def test_a_repeated_or_unknown_condition_is_refused_with_the_choice_kept(app: FastAPI, db: Session) -> None:
    bot, participant = on_the_order_page(app, db)
    before = conditions_of(db, participant)
    refused = bot.submit("/s/order", {"session_1": "QS", "session_2": "QS", "session_3": "Q"})
    assert refused.status_code == 400 and bot.path == "/s/order"
    assert "QS is not one of yours, or is chosen twice" in refused.text
    assert refused.text.count("is not one of yours, or is chosen twice") == 3
    kept = bot.order_offered()
    assert (kept["session_1"], kept["session_2"]) == ("QS", "QS"), "the choice is shown again"
    assert conditions_of(db, participant) == before


def test_studies_with_a_balanced_order_have_no_order_page(app: FastAPI, db: Session) -> None:
    enrolled = enrol_committed(db, load_bundled(db, "demo"))[0]
    bot = Bot(app)
    bot.through_intake(f"/join/{enrolled.token}")
    assert bot.path == "/s/tutorial"
    assert bot.open("/s/order").url.path == "/s/tutorial", "the page is not part of this study"

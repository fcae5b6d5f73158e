"""Accounts in the browser: administrators add them and change roles (audited, before and
after; the account's sessions end so the role applies at once); nobody else may."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi import FastAPI
from sqlalchemy import Engine, select
from sqlalchemy.orm import Session

from app.core.db import make_session_factory
from app.models import AuditEvent, Researcher, Role
from app.researchers.service import create_researcher
from tests.fixtures.web import load_bundled, make_app, signed_in_researcher, web_settings

pytestmark = pytest.mark.db


@pytest.fixture
def app(engine: Engine, tmp_path: Path) -> FastAPI:
    return make_app(web_settings(str(tmp_path)), make_session_factory(engine))


def test_an_administrator_adds_an_account_that_can_sign_in(app: FastAPI, db: Session) -> None:
    create_researcher(db, "root", "a long password", Role.ADMINISTRATOR)
    db.commit()
    admin = signed_in_researcher(app, "root")
    admin.open("/researcher/accounts")
    form = {"username": "grace", "role": "assistant", "password": "another long one"}
    admin.submit("/researcher/accounts", form)
    assert admin.path == "/researcher/accounts" and "Saved: grace" in admin.page.text  # type: ignore[union-attr]
    grace = signed_in_researcher(app, "grace", "another long one")
    assert grace.open("/researcher/studies/load").status_code == 403, "an assistant"
    event = db.scalars(select(AuditEvent).where(AuditEvent.action == "account_created")).one()
    assert event.detail == {"username": "grace", "role": "assistant"}
    assert event.actor.startswith("researcher:")


@pytest.mark.parametrize(
    ("form", "message"),
    [
        ({"username": "ada lovelace", "role": "researcher", "password": "a long password"}, "A username is"),
        ({"username": "ada", "role": "boss", "password": "a long password"}, "No role"),
        ({"username": "ada", "role": "researcher", "password": "short"}, "at least 10 characters"),
        ({"username": "root", "role": "researcher", "password": "a long password"}, "is taken"),
    ],
)
def test_a_bad_account_is_refused_with_its_reason_and_nothing_is_stored(
    app: FastAPI, db: Session, form: dict[str, str], message: str
) -> None:
    create_researcher(db, "root", "a long password", Role.ADMINISTRATOR)
    db.commit()
    admin = signed_in_researcher(app, "root")
    admin.open("/researcher/accounts")
    answer = admin.submit("/researcher/accounts", form)
    assert answer.status_code == 400 and message in answer.text
    db.expire_all()
    assert db.scalars(select(Researcher.username)).all() == ["root"]
    assert db.scalars(select(AuditEvent)).all() == []


def test_a_role_change_applies_at_once_and_the_last_administrator_stays(app: FastAPI, db: Session) -> None:
    root = create_researcher(db, "root", "a long password", Role.ADMINISTRATOR)
    ada = create_researcher(db, "ada", "a long password", Role.RESEARCHER)
    db.commit()
    admin = signed_in_researcher(app, "root")
    researcher = signed_in_researcher(app, "ada")
    assert researcher.open("/researcher/audit").status_code == 200
    admin.open("/researcher/accounts")
    admin.submit(f"/researcher/accounts/{ada.id}/role", {"role": "assistant"})
    assert researcher.open("/researcher/audit").url.path == "/researcher/login", "signed out by the change"
    again = signed_in_researcher(app, "ada")
    assert again.open("/researcher/audit").status_code == 403
    refused = admin.submit(f"/researcher/accounts/{root.id}/role", {"role": "researcher"})
    assert refused.status_code == 400 and "last administrator" in refused.text
    event = db.scalars(select(AuditEvent).where(AuditEvent.action == "role_changed")).one()
    assert event.detail == {"username": "ada", "before": "researcher", "after": "assistant"}


def test_only_administrators_manage_accounts(app: FastAPI, db: Session) -> None:
    create_researcher(db, "ada", "a long password", Role.RESEARCHER)
    db.commit()
    researcher = signed_in_researcher(app, "ada")
    assert researcher.open("/researcher/accounts").status_code == 403
    form = {"username": "eve", "role": "administrator", "password": "a long password"}
    assert researcher.submit("/researcher/accounts", form).status_code == 403
    assert researcher.submit("/researcher/accounts/1/role", {"role": "administrator"}).status_code == 403
    db.expire_all()
    assert db.scalars(select(Researcher.username)).all() == ["ada"]
    assert db.scalars(select(Researcher.role)).all() == ["researcher"]


def test_an_administrator_assigns_an_assistant_studies_whose_monitor_they_then_see(
    app: FastAPI, db: Session
) -> None:
    for slug in ("demo", "exp1-soccer"):
        load_bundled(db, slug)
    create_researcher(db, "root", "a long password", Role.ADMINISTRATOR)
    assistant = create_researcher(db, "grace", "another long one", Role.ASSISTANT)
    create_researcher(db, "ada", "yet another long one", Role.RESEARCHER)
    db.commit()
    grace = signed_in_researcher(app, "grace", "another long one")
    assert grace.open("/researcher/studies/demo/monitor").status_code == 403
    assert "Live monitor" not in grace.open("/researcher").text, "no study is theirs yet"
    admin = signed_in_researcher(app, "root")
    page = admin.open("/researcher/accounts")
    assert 'name="study-demo"' in page.text and 'name="study-exp1-soccer"' in page.text
    admin.submit(f"/researcher/accounts/{assistant.id}/studies", {"study-demo": "on"})
    assert "Saved: grace" in admin.page.text  # type: ignore[union-attr]
    assert grace.open("/researcher/studies/demo/monitor").status_code == 200
    assert grace.open("/researcher/studies/exp1-soccer/monitor").status_code == 403
    overview = grace.open("/researcher").text
    assert "/researcher/studies/demo/monitor" in overview and "exp1-soccer" not in overview
    ada = db.scalars(select(Researcher).where(Researcher.username == "ada")).one()
    refused = admin.submit(f"/researcher/accounts/{ada.id}/studies", {"study-demo": "on"})
    assert refused.status_code == 400 and "only assistants are assigned studies" in refused.text
    unknown = admin.submit(f"/researcher/accounts/{assistant.id}/studies", {"study-nope": "on"})
    assert unknown.status_code == 400 and "No study &#39;nope&#39;" in unknown.text
    admin.submit(f"/researcher/accounts/{assistant.id}/studies", {})
    assert grace.open("/researcher/studies/demo/monitor").status_code == 403, "unassigned again"
    details = [
        e.detail
        for e in db.scalars(
            select(AuditEvent).where(AuditEvent.action == "assistant_assigned").order_by(AuditEvent.id)
        )
    ]
    assert details == [
        {"username": "grace", "before": [], "after": ["demo"]},
        {"username": "grace", "before": ["demo"], "after": []},
    ]

"""The rest of what was seen: proxies, sign-in limits and timing, sign-out, files, logs, headers."""

from __future__ import annotations

import hashlib
import stat
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient
from sqlalchemy import text
from sqlalchemy.exc import OperationalError, SQLAlchemyError
from sqlalchemy.orm import Session

from app.core.db import make_engine
from app.researchers import service as researchers
from app.serve import proxy_options
from tests.app.hardening.conftest import MakeApp, in_editor, served
from tests.fixtures.web import Bot, enrol_committed, load_bundled, web_settings


@pytest.mark.db
def test_x_forwarded_for_from_loopback_does_not_escape_the_join_limit(make: MakeApp, db: Session) -> None:
    app = make(JOINS_PER_MINUTE="3")
    statuses = []
    with served(app, **proxy_options(app.state.settings)) as base, httpx.Client(base_url=base) as client:
        page = client.get("/join").text
        token = page.split('name="csrf-token" content="')[1].split('"')[0]
        for n in range(5):
            answer = client.post(
                "/join",
                data={"csrf_token": token, "code": "WRONG-CODE"},
                headers={"X-Forwarded-For": f"10.0.0.{n}"},
            )
            statuses.append(answer.status_code)
    assert statuses == [400, 400, 400, 429, 429]


def test_a_configured_proxy_is_believed() -> None:
    settings = web_settings("/tmp", SASSLAB_TRUSTED_PROXIES="10.1.1.1, 10.1.1.2")
    assert proxy_options(settings) == {"proxy_headers": True, "forwarded_allow_ips": "10.1.1.1,10.1.1.2"}
    assert proxy_options(web_settings("/tmp")) == {"proxy_headers": False}


@pytest.mark.db
def test_a_room_joining_from_one_address_is_not_limited_only_wrong_codes_count(
    make: MakeApp, db: Session
) -> None:
    app = make(JOINS_PER_MINUTE="3")
    room = enrol_committed(db, load_bundled(db, "demo"), 5)
    for enrolled in room:
        bot = Bot(app)
        bot.open("/join")
        bot.submit("/join", {"code": enrolled.code.lower()})
        assert bot.path == "/s/consent", "every participant of the room gets in"
    guesser = Bot(app)
    guesser.open("/join")
    codes = [guesser.submit("/join", {"code": "AAAA-AAAA"}).status_code for _ in range(4)]
    assert codes == [400, 400, 400, 429]


@pytest.mark.db
def test_static_checks_are_rate_limited(make: MakeApp, db: Session) -> None:
    app = make(CHECKS_PER_MINUTE="2")
    bot, _ = in_editor(app, db)
    answers = [bot.api("POST", "/api/editor/check", {"source": "x = 1\n"}) for _ in range(3)]
    assert [a.status_code for a in answers] == [200, 200, 429]
    assert answers[-1].json()["retry_after"] >= 1


@pytest.mark.db
def test_a_missing_username_costs_the_same_password_hashing_as_a_wrong_password(
    db: Session, monkeypatch: pytest.MonkeyPatch
) -> None:
    researchers.create_researcher(db, "ada", "a long password")
    db.commit()
    calls: list[int] = []
    real = hashlib.scrypt

    def counted(*args: Any, **kwargs: Any) -> bytes:
        calls.append(kwargs["n"])
        return real(*args, **kwargs)

    monkeypatch.setattr(hashlib, "scrypt", counted)
    assert researchers.authenticate(db, "ada", "wrong password") is None
    wrong_password = list(calls)
    calls.clear()
    assert researchers.authenticate(db, "nobody", "wrong password") is None
    assert calls == wrong_password == [2**14], "one scrypt of the same cost either way"


@pytest.mark.db
def test_a_researchers_cookie_stops_working_after_sign_out(app: FastAPI, db: Session) -> None:
    researchers.create_researcher(db, "ada", "a long password")
    db.commit()
    bot = Bot(app)
    bot.open("/researcher/login")
    bot.submit("/researcher/login", {"username": "ada", "password": "a long password"})
    assert bot.path == "/researcher"
    copied = dict(bot.client.cookies)
    bot.submit("/researcher/logout")
    thief = TestClient(app, base_url="http://testserver", cookies=copied)
    assert thief.get("/researcher", follow_redirects=False).headers["location"] == "/researcher/login"


@pytest.mark.db
def test_a_participant_can_sign_out_of_a_shared_machine_and_the_old_cookie_stops_working(
    app: FastAPI, db: Session
) -> None:
    bot, _ = in_editor(app, db)
    page = bot.open("/s/editor")
    assert 'action="/signout"' in page.text
    copied = dict(bot.client.cookies)
    bot.submit("/signout")
    assert bot.path == "/join"
    assert bot.open("/s/").url.path == "/join"
    next_person = TestClient(app, base_url="http://testserver", cookies=copied)
    assert next_person.get("/s/", follow_redirects=False).headers["location"] == "/join"


def test_the_sqlite_file_is_readable_by_its_owner_only(tmp_path: Path) -> None:
    path = tmp_path / "data" / "sasslab.db"
    engine = make_engine(f"sqlite:///{path}")
    with engine.begin() as connection:
        connection.execute(text("CREATE TABLE t (x TEXT)"))
    engine.dispose()
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700


def test_database_errors_do_not_carry_the_statements_parameters(tmp_path: Path) -> None:
    engine = make_engine(f"sqlite:///{tmp_path / 'x.db'}")
    try:
        with pytest.raises(SQLAlchemyError) as error, engine.begin() as connection:
            connection.execute(
                text("INSERT INTO missing VALUES (:code)"), {"code": "def secret_agent(): ..."}
            )
    finally:
        engine.dispose()
    assert "secret_agent" not in str(error.value)


@pytest.mark.db
def test_the_api_schema_is_not_served_and_every_answer_has_the_security_headers(
    app: FastAPI, db: Session
) -> None:
    client = TestClient(app)
    assert client.get("/openapi.json").status_code == 404
    assert client.get("/docs").status_code == 404
    bot, _ = in_editor(app, db)
    for answer in (
        bot.open("/s/editor"),
        bot.api("GET", "/api/editor/state"),
        client.get("/static/js/saver.js"),
    ):
        assert "frame-ancestors 'none'" in answer.headers["content-security-policy"]
        assert "script-src 'self'" in answer.headers["content-security-policy"]
        assert answer.headers["x-frame-options"] == "DENY"
        assert answer.headers["x-content-type-options"] == "nosniff"


@pytest.mark.db
def test_with_the_database_locked_the_editor_page_says_so_plainly(
    app: FastAPI, db: Session, monkeypatch: pytest.MonkeyPatch
) -> None:
    bot, _ = in_editor(app, db)

    def locked(*_: Any, **__: Any) -> None:
        raise OperationalError("UPDATE participants", {}, Exception("database is locked"))

    monkeypatch.setattr("app.participation.service.resolve_page", locked)
    browser = TestClient(
        app, base_url="http://testserver", cookies=dict(bot.client.cookies), raise_server_exceptions=False
    )
    page = browser.get("/s/editor")
    assert page.status_code == 503 and "busy" in page.text and "<html" in page.text

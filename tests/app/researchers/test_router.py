"""Researchers sign in and see who is where; participants cannot."""

from __future__ import annotations

from pathlib import Path

import pytest
from sqlalchemy import Engine
from sqlalchemy.orm import Session

from app.core.db import make_session_factory
from app.models import Role
from app.researchers.service import create_researcher
from tests.fixtures.web import Bot, enrol_committed, load_bundled, make_app, web_settings

pytestmark = pytest.mark.db


def test_sign_in_then_the_overview_shows_participants(engine: Engine, db: Session, tmp_path: Path) -> None:
    app = make_app(web_settings(str(tmp_path), JOINS_PER_MINUTE="5"), make_session_factory(engine))
    enrolled = enrol_committed(db, load_bundled(db, "demo"), 2)
    create_researcher(db, "ada", "a long password", Role.RESEARCHER)
    db.commit()
    bot = Bot(app)
    assert bot.open("/researcher").url.path == "/researcher/login"
    assert bot.submit("/researcher/login", {"username": "ada", "password": "wrong"}).status_code == 400
    bot.submit("/researcher/login", {"username": "ada", "password": "a long password"})
    assert bot.path == "/researcher"
    for e in enrolled:  # researchers see pseudonyms, never the codes that sign participants in
        assert e.participant.pseudonym in bot.page.text  # type: ignore[union-attr]
        assert e.code not in bot.page.text  # type: ignore[union-attr]
    participant = Bot(app)
    participant.open(f"/join/{enrolled[0].token}")
    assert participant.open("/researcher").url.path == "/researcher/login"


def test_password_guessing_is_rate_limited(engine: Engine, db: Session, tmp_path: Path) -> None:
    app = make_app(web_settings(str(tmp_path), JOINS_PER_MINUTE="3"), make_session_factory(engine))
    bot = Bot(app)
    bot.open("/researcher/login")
    guesses = [bot.submit("/researcher/login", {"username": "x", "password": "y"}) for _ in range(5)]
    codes = [guess.status_code for guess in guesses]
    assert codes[:3] == [400, 400, 400] and codes[3:] == [429, 429]

"""A participant's browser for tests: follows the server's pages, carries the CSRF token."""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.testclient import TestClient
from httpx import Response
from sqlalchemy.orm import Session, sessionmaker

from app.core.config import Settings, get_settings
from app.jobs import sender
from app.main import create_app
from app.models import StudyVersion
from app.participation.service import Enrolment, enrol
from app.studies.schemas import STUDIES_DIR
from app.studies.service import load_study_path

CSRF = re.compile(r'<meta name="csrf-token" content="([^"]+)"')


def web_settings(data_dir: str, **fields: Any) -> Settings:
    """Settings for an app under test: its own data folder and a fixed secret."""
    return Settings.model_validate(
        {
            "SASSLAB_DATA_DIR": data_dir,
            "SASSLAB_SECRET_KEY": "test-secret-key",
            "SASSLAB_BASE_URL": "http://testserver",
            **fields,
        }
    )


def make_app(settings: Settings, sessions: sessionmaker[Session]) -> FastAPI:
    """The web app on the test database, without the background scheduler."""
    return create_app(settings, sessions, scheduler=False)


def load_bundled(db: Session, name: str) -> StudyVersion:
    """One of the bundled study files, loaded."""
    version = load_study_path(db, STUDIES_DIR / f"{name}.toml")
    db.commit()
    return version


def enrol_committed(db: Session, version: StudyVersion, count: int = 1) -> list[Enrolment]:
    """Participants enrolled and committed."""
    enrolled = enrol(db, version, count)
    db.commit()
    return enrolled


@contextmanager
def private_broker(folder: Path, monkeypatch: Any) -> Iterator[None]:
    """Jobs sent during the test go to an embedded broker in ``folder``."""
    monkeypatch.setenv("SASSLAB_DATA_DIR", str(folder / "broker-data"))
    monkeypatch.delenv("REDIS_URL", raising=False)
    get_settings.cache_clear()
    sender.cache_clear()
    try:
        yield
    finally:
        get_settings.cache_clear()
        sender.cache_clear()


class Bot:
    """One participant's browser: its own cookies, the page it is on, the page's CSRF token."""

    def __init__(self, app: FastAPI) -> None:
        self.client = TestClient(app, base_url="http://testserver")
        self.csrf = ""
        self.page: Response | None = None

    def open(self, url: str) -> Response:
        """Visit a URL, follow redirects, keep the page's CSRF token."""
        response = self.client.get(url, follow_redirects=True)
        self.page = response
        match = CSRF.search(response.text)
        if match:
            self.csrf = match.group(1)
        return response

    @property
    def path(self) -> str:
        """Where the last visit ended."""
        assert self.page is not None
        return self.page.url.path

    def submit(self, path: str, data: dict[str, str] | None = None, csrf: str | None = None) -> Response:
        """Post a page's form and follow where the server sends the browser."""
        form = {"csrf_token": self.csrf if csrf is None else csrf, **(data or {})}
        response = self.client.post(path, data=form, follow_redirects=True)
        self.page = response
        match = CSRF.search(response.text)
        if match:
            self.csrf = match.group(1)
        return response

    def api(self, method: str, path: str, json: Any = None, csrf: str | None = None) -> Response:
        """A call of the page's script, with the CSRF header."""
        headers = {"X-CSRF-Token": self.csrf if csrf is None else csrf}
        return self.client.request(method, path, json=json, headers=headers)

    def editor_data(self) -> dict[str, Any]:
        """The editor page's starting data."""
        import json as json_module

        assert self.page is not None
        found = re.search(
            r'<script id="editor-data" type="application/json">(.*?)</script>', self.page.text, re.S
        )
        assert found, "the editor page has no data"
        data: dict[str, Any] = json_module.loads(found.group(1))
        return data

    def through_intake(self, link: str) -> None:
        """Join by link, consent, leave demographics blank: to the tutorial."""
        self.open(link)
        assert self.path == "/s/consent", self.path
        self.submit("/s/consent", {"agree": "yes"})
        assert self.path == "/s/demographics"
        self.submit("/s/demographics", {})
        assert self.path == "/s/tutorial", self.path

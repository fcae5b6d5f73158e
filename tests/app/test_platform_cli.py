"""The platform's commands: study files, enrolment, researcher accounts, and serve's first start."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner, Result
from sqlalchemy import func, select

from app.cli import main
from app.core.config import get_settings
from app.core.db import make_engine, make_session_factory
from app.models import Participant, Researcher, StudyVersion
from app.serve import prepare
from app.studies.schemas import STUDIES_DIR

pytestmark = pytest.mark.db


@pytest.fixture
def data(database_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """The commands' settings: the test's database and data folder."""
    monkeypatch.setenv("DATABASE_URL", database_url)
    monkeypatch.setenv("SASSLAB_DATA_DIR", str(tmp_path / "data"))
    get_settings.cache_clear()
    yield database_url
    get_settings.cache_clear()


def sasslab(*args: str, stdin: str | None = None) -> Result:
    """Run a command."""
    return CliRunner().invoke(main, list(args), input=stdin)


def count(url: str, model: type) -> int:
    """Rows of a table."""
    with make_session_factory(make_engine(url))() as db:
        return db.scalar(select(func.count()).select_from(model)) or 0


def test_a_bad_study_file_is_refused_with_every_problem(data: str, tmp_path: Path) -> None:
    broken = tmp_path / "broken.toml"
    broken.write_text(
        (STUDIES_DIR / "demo.toml")
        .read_text()
        .replace('"soccer-v1"', '"socer-v1"')
        .replace('conditions = ["QS", "QA"]', 'conditions = ["QS", "QX"]')
    )
    for command in ("check", "load"):
        result = sasslab("study", command, str(broken))
        assert result.exit_code == 1
        assert "socer-v1" in result.output and "QX" in result.output
    assert count(data, StudyVersion) == 0


def test_loading_a_study_twice_makes_one_version_and_enrolment_prints_links(data: str) -> None:
    path = str(STUDIES_DIR / "exp2-pursuit.toml")
    assert "version 1" in sasslab("study", "load", path).output
    assert "version 1" in sasslab("study", "load", path).output
    result = sasslab("participants", "add", "exp2-pursuit", "--count", "12", "--json")
    assert result.exit_code == 0, result.output
    rows = json.loads(result.stdout)
    for group in ("pursuit", "mario"):  # two equal groups, each with all six orders
        orders = [tuple(row["order"]) for row in rows if row["group"] == group]
        assert len(orders) == 6 and len(set(orders)) == 6
    assert all(row["link"].startswith("http://127.0.0.1:8000/join/") for row in rows)
    assert count(data, Participant) == 12
    missing = sasslab("participants", "add", "no-such-study")
    assert missing.exit_code == 1 and "study load" in missing.output


def test_researcher_accounts(data: str) -> None:
    assert sasslab("researcher", "add", "ada", "--role", "assistant", stdin="short\nshort\n").exit_code == 1
    ok = sasslab("researcher", "add", "ada", "--role", "assistant", stdin="long enough pw\nlong enough pw\n")
    assert ok.exit_code == 0, ok.output
    assert count(data, Researcher) == 1


def test_the_first_start_prepares_the_demo_and_later_starts_reuse_it(data: str) -> None:
    first = prepare(get_settings())
    again = prepare(get_settings())
    assert first == again
    assert len(first.participant_links) == 2 and first.password
    assert count(data, Participant) == 2
    assert count(data, StudyVersion) == len(list(STUDIES_DIR.glob("*.toml")))
    mode = (get_settings().data_dir / "researcher-password").stat().st_mode & 0o777
    assert mode == 0o600


def test_a_session_clock_is_paused_and_extended_with_reasons(data: str) -> None:
    from app.editor.service import start_editing
    from app.models import AuditEvent, StudySession

    sasslab("study", "load", str(STUDIES_DIR / "demo.toml"))
    added = json.loads(sasslab("participants", "add", "demo", "--json").stdout)[0]
    code, pseudonym = added["code"], added["pseudonym"]
    assert sasslab("session", "pause", code, "--reason", "too early").exit_code == 1, "not editing yet"
    with make_session_factory(make_engine(data))() as db, db.begin():
        session = db.scalar(select(StudySession).where(StudySession.number == 1))
        assert session is not None
        start_editing(session)
    assert "min left" in sasslab("session", "extend", code, "--minutes", "5", "--reason", "slow queue").output
    assert sasslab("session", "pause", code, "--reason", "fire alarm").exit_code == 0
    assert sasslab("session", "resume", pseudonym.lower(), "--reason", "back").exit_code == 0
    assert sasslab("session", "pause", "ZZZZ-ZZZZ", "--reason", "x").exit_code == 1
    assert count(data, AuditEvent) == 3

"""The Alembic history against the models, on SQLite and, when configured, PostgreSQL."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from alembic.script import ScriptDirectory
from alembic.util import CommandError
from sqlalchemy import inspect, text, update
from sqlalchemy.exc import IntegrityError

from app.core.config import get_settings
from app.core.db import alembic_config, make_engine, make_session_factory, upgrade
from app.core.security import code_digest
from app.models import Base, Participant, Run, StudySession
from app.participation.service import by_code
from tests.fixtures.runs import make_batch, make_run, make_session

pytestmark = pytest.mark.db

TABLES = {
    "alembic_version",
    "evaluations",
    "runs",
    "run_batches",
    "researchers",
    "studies",
    "study_versions",
    "participants",
    "consents",
    "demographics",
    "sessions",
    "code_snapshots",
    "submissions",
    "tlx_responses",
    "likert_answers",
    "page_events",
    "audit_events",
    "worker_heartbeats",
    "study_assistants",
    "interview_answers",
    "submission_tags",
}


def current_revision(url: str) -> str | None:
    """The revision the database is at."""
    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            return MigrationContext.configure(connection).get_current_revision()
    finally:
        engine.dispose()


def table_names(url: str) -> set[str]:
    """The tables in the database."""
    engine = make_engine(url)
    try:
        return set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


def head() -> str | None:
    """The newest revision in migrations/."""
    return ScriptDirectory.from_config(alembic_config()).get_current_head()


def test_upgrade_creates_the_tables(database_url: str) -> None:
    upgrade(database_url)
    assert table_names(database_url) == TABLES
    assert current_revision(database_url) == head()


def test_the_migrated_schema_matches_the_models(migrated_url: str) -> None:
    engine = make_engine(migrated_url)
    try:
        with engine.connect() as connection:
            context = MigrationContext.configure(
                connection, opts={"compare_type": True, "compare_server_default": True}
            )
            assert compare_metadata(context, Base.metadata) == []
    finally:
        engine.dispose()


def test_upgrading_again_changes_nothing_and_keeps_the_data(database_url: str) -> None:
    upgrade(database_url)
    engine = make_engine(database_url)
    with make_session_factory(engine)() as session:
        session.add(make_run(batches=[make_batch()]))
        session.commit()
    upgrade(database_url)
    with make_session_factory(engine)() as session:
        assert [len(run.batches) for run in session.query(Run)] == [1]
    engine.dispose()
    assert current_revision(database_url) == head()


def test_downgrade_removes_everything_and_upgrade_restores_it(database_url: str) -> None:
    upgrade(database_url)
    command.downgrade(alembic_config(database_url), "base")
    assert table_names(database_url) == {"alembic_version"}
    upgrade(database_url)
    assert table_names(database_url) == TABLES


def test_constraint_names_follow_the_convention(migrated_url: str) -> None:
    engine = make_engine(migrated_url)
    try:
        inspector = inspect(engine)
        tables = ("evaluations", "runs", "run_batches")
        foreign_keys = {fk["name"] for table in tables for fk in inspector.get_foreign_keys(table)}
        uniques = {uq["name"] for table in tables for uq in inspector.get_unique_constraints(table)}
        checks = {ck["name"] for table in tables for ck in inspector.get_check_constraints(table)}
        indexes = {ix["name"] for table in tables for ix in inspector.get_indexes(table)} - uniques
        assert foreign_keys == {
            "fk_runs_evaluation_id_evaluations",
            "fk_run_batches_run_id_runs",
            "fk_runs_session_id_sessions",
            "fk_evaluations_submission_id_submissions",
            "fk_evaluations_study_id_studies",
            "fk_evaluations_participant_id_participants",
        }
        assert uniques == {"uq_runs_evaluation_id_repetition", "uq_run_batches_run_id_repetition_index"}
        assert checks == {"ck_evaluations_status", "ck_runs_kind", "ck_runs_status"}
        assert indexes == {
            "ix_evaluations_submission_id",
            "ix_evaluations_study_id",
            "ix_runs_status_heartbeat_at",
            "ix_runs_session_id_status",
        }
    finally:
        engine.dispose()


def test_upgrade_works_from_any_directory(
    database_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    upgrade(database_url)
    assert table_names(database_url) == TABLES


def test_upgrade_without_a_url_migrates_the_configured_database(
    database_url: str, clean_settings: pytest.MonkeyPatch
) -> None:
    clean_settings.setenv("DATABASE_URL", database_url)
    upgrade()
    assert table_names(database_url) == TABLES
    assert get_settings().effective_database_url == database_url


def test_offline_mode_writes_the_sql(database_url: str) -> None:
    config = alembic_config(database_url)
    config.output_buffer = io.StringIO()
    # SQLite adds a foreign key by copying the table (0002), which needs a live database;
    # 0006 hashes stored codes in Python, which SQL cannot.
    target = "0001" if database_url.startswith("sqlite") else "0005"
    command.upgrade(config, target, sql=True)
    sql = config.output_buffer.getvalue()
    assert "CREATE TABLE run_batches" in sql
    assert table_names(database_url) <= {"alembic_version"}


def test_offline_mode_stops_at_the_code_digests_with_a_message(database_url: str) -> None:
    if database_url.startswith("sqlite"):
        pytest.skip("SQLite's offline mode stops earlier, at 0002")
    config = alembic_config(database_url)
    config.output_buffer = io.StringIO()
    with pytest.raises(CommandError, match="run it against the database"):
        command.upgrade(config, "head", sql=True)
    assert table_names(database_url) <= {"alembic_version"}


def test_stored_codes_become_their_digests_and_sign_in_still_works(database_url: str) -> None:
    command.upgrade(alembic_config(database_url), "0005")
    engine = make_engine(database_url)
    with engine.begin() as connection:
        connection.execute(
            text("INSERT INTO studies (slug, title, created_at) VALUES ('s', 'S', CURRENT_TIMESTAMP)")
        )
        connection.execute(
            text(
                "INSERT INTO study_versions (study_id, number, definition, source, sha256, created_at)"
                " VALUES (1, 1, '{}', '', 'x', CURRENT_TIMESTAMP)"
            )
        )
        connection.execute(
            text(
                "INSERT INTO participants (study_version_id, code, token_sha256, enrolment, group_key,"
                " condition_order, order_index, page, session_number, enrolled_at)"
                " VALUES (1, 'K7MQ-2XPA', 't', 1, 'g', '[]', 0, 'consent', 1, CURRENT_TIMESTAMP)"
            )
        )
    upgrade(database_url)
    with make_session_factory(engine)() as session:
        participant = session.query(Participant).one()
        assert participant.code_digest == code_digest("k7mq 2xpa")
        assert by_code(session, "K7MQ2XPA") is participant
    command.downgrade(alembic_config(database_url), "0005")
    with engine.connect() as connection:
        assert connection.execute(text("SELECT code FROM participants")).scalar_one() == "P0001"
    engine.dispose()


def test_the_procedure_rename_keeps_stored_runs_and_their_requests(database_url: str) -> None:
    command.upgrade(alembic_config(database_url), "0002")
    engine = make_engine(database_url)
    with engine.begin() as connection:
        connection.execute(
            text(
                "INSERT INTO runs (kind, status, domain, condition, protocol, seed, request, result,"
                " engine_version, limits, attempt, cancel_requested, queued_at)"
                " VALUES ('test', 'succeeded', 'soccer-v1', 'Q', 'evaluate', 3, :request, :result,"
                " 'old-engine', '{}', 1, false, CURRENT_TIMESTAMP)"
            ),
            {
                "request": json.dumps({"domain": "soccer-v1", "condition": "Q", "protocol": "evaluate"}),
                "result": json.dumps({"protocol": "evaluate", "average": 0.6}),
            },
        )
    upgrade(database_url)
    with make_session_factory(engine)() as session:
        run = session.query(Run).one()
        assert run.procedure == "evaluate"
        assert run.request == {"domain": "soccer-v1", "condition": "Q", "procedure": "evaluate"}
        assert run.result == {"procedure": "evaluate", "average": 0.6}
    command.downgrade(alembic_config(database_url), "0002")
    with engine.connect() as connection:
        assert connection.execute(text("SELECT protocol FROM runs")).scalar_one() == "evaluate"
    engine.dispose()


def test_the_debrief_page_is_allowed_and_a_downgrade_sends_its_readers_to_done(database_url: str) -> None:
    upgrade(database_url)
    engine = make_engine(database_url)
    with make_session_factory(engine)() as session:
        participant = session.get_one(StudySession, make_session(session)).participant_id
        session.execute(update(Participant).where(Participant.id == participant).values(page="debrief"))
        session.commit()
    command.downgrade(alembic_config(database_url), "0003")
    with engine.connect() as connection:
        assert connection.execute(text("SELECT page FROM participants")).scalar_one() == "done"
        with pytest.raises(IntegrityError):
            connection.execute(text("UPDATE participants SET page = 'debrief'"))
    upgrade(database_url)
    with engine.begin() as connection:
        connection.execute(text("UPDATE participants SET page = 'debrief'"))
    engine.dispose()

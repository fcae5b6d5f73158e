"""How Alembic reaches the database: the settings' URL unless upgrade(url) gave one."""

from __future__ import annotations

from logging.config import fileConfig
from typing import Any

from alembic import context
from sqlalchemy import Connection
from sqlalchemy.engine import URL, make_url

from app.core.config import get_settings
from app.core.db import make_engine
from app.models import Base

config = context.config
# Only the alembic command sets up logging: from the app (app.core.db.alembic_config),
# fileConfig would replace the app's own logging configuration.
if config.config_file_name is not None and config.attributes.get("configure_logging", True):
    fileConfig(config.config_file_name, disable_existing_loggers=False)


def database_url() -> URL:
    """The URL given by upgrade(url), else the settings' database."""
    return make_url(config.attributes.get("url") or get_settings().effective_database_url)


def configure(dialect: str, **options: Any) -> None:
    """Configure the migration context; on SQLite, tables are altered by copying them (batch mode)."""
    context.configure(
        target_metadata=Base.metadata,
        render_as_batch=dialect == "sqlite",
        compare_type=True,
        **options,
    )


def run_offline() -> None:
    """Write the SQL to stdout instead of running it."""
    url = database_url()
    configure(url.get_backend_name(), url=url, literal_binds=True)
    with context.begin_transaction():
        context.run_migrations()


def run_online() -> None:
    """Run the migrations on the database."""
    engine = make_engine(database_url())
    try:
        with engine.connect() as connection:
            if connection.dialect.name == "sqlite":
                disable_sqlite_foreign_keys(connection)
            configure(connection.dialect.name, connection=connection)
            with context.begin_transaction():
                context.run_migrations()
    finally:
        # The pooled connection has foreign keys off: it must not serve anything else.
        engine.dispose()


def disable_sqlite_foreign_keys(connection: Connection) -> None:
    """Foreign keys off while migrating; SQLite ignores the pragma inside a transaction."""
    # Batch mode drops and recreates a table; with foreign keys on, dropping runs would
    # cascade and delete every run_batches row. The commit ends the transaction SQLAlchemy
    # began for the pragma, so that the migrations run in one of their own.
    connection.exec_driver_sql("PRAGMA foreign_keys=OFF")
    connection.commit()


if context.is_offline_mode():
    run_offline()
else:
    run_online()

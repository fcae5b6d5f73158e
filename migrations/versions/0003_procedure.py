"""One word per idea: the columns and stored requests say "procedure", not "protocol".

Revision ID: 0003
Revises: 0002
Created: 2026-12-18
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

TABLES = ("runs", "evaluations")


def upgrade() -> None:
    """Rename the column and the key in every stored request and result."""
    rename("protocol", "procedure")


def downgrade() -> None:
    """Give the old names back."""
    rename("procedure", "protocol")


def rename(old: str, new: str) -> None:
    """Rename the column of both tables, then the key inside their JSON documents."""
    for table in TABLES:
        with op.batch_alter_table(table) as batch:
            batch.alter_column(old, new_column_name=new, existing_type=sa.String(32), existing_nullable=False)
        rename_json_keys(table, old, new)


def rename_json_keys(table: str, old: str, new: str) -> None:
    """Rename the key inside ``request`` and ``result`` (its value is a procedure's name)."""
    # Plain SQL rather than rows read in Python, so that offline mode can write it too.
    postgres = op.get_context().dialect.name == "postgresql"
    for column in ("request", "result"):
        if postgres:
            op.execute(
                f"UPDATE {table} SET {column} = ({column} - '{old}')"
                f" || jsonb_build_object('{new}', {column} -> '{old}') WHERE {column} ? '{old}'"
            )
        else:
            op.execute(
                f"UPDATE {table} SET {column} = json_set(json_remove({column}, '$.{old}'), '$.{new}',"
                f" json_extract({column}, '$.{old}')) WHERE json_type({column}, '$.{old}') IS NOT NULL"
            )

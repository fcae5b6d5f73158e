"""One word per idea: the columns and stored requests say "procedure", not "protocol".

Revision ID: 0003
Revises: 0002
Created: 2026-12-18
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JSON = sa.JSON(none_as_null=True).with_variant(postgresql.JSONB(none_as_null=True), "postgresql")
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
    """Rewrite ``request`` and ``result`` where they hold the old key (a few rows a study)."""
    documents = sa.table(
        table, sa.column("id", sa.Integer), sa.column("request", JSON), sa.column("result", JSON)
    )
    connection = op.get_bind()
    for row in connection.execute(sa.select(documents)).all():
        changes = {
            name: renamed(value, old, new)
            for name, value in (("request", row.request), ("result", row.result))
            if isinstance(value, dict) and old in value
        }
        if changes:
            connection.execute(sa.update(documents).where(documents.c.id == row.id).values(**changes))


def renamed(document: dict, old: str, new: str) -> dict:
    """The document with its key ``old`` called ``new``, order kept."""
    return {new if key == old else key: value for key, value in document.items()}

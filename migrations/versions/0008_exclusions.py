"""A participant can be excluded from the analysis, with the researcher's reason.

Revision ID: 0008
Revises: 0007
Created: 2026-12-21
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Frozen here rather than imported from app.models (see 0001).
TIMESTAMP = sa.DateTime(timezone=True)


def upgrade() -> None:
    """When and why a participant was excluded (both empty: included)."""
    with op.batch_alter_table("participants") as batch:
        batch.add_column(sa.Column("excluded_at", TIMESTAMP, nullable=True))
        batch.add_column(sa.Column("excluded_reason", sa.String(1000), nullable=True))


def downgrade() -> None:
    """Drop them again."""
    with op.batch_alter_table("participants") as batch:
        batch.drop_column("excluded_reason")
        batch.drop_column("excluded_at")

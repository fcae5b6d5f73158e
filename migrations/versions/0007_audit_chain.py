"""The audit log's chain: each row keeps the digest of the row before it and its own.

Rows written before this migration stay unchained (both columns empty): the chain begins
with the first row written after it.

Revision ID: 0007
Revises: 0006
Created: 2026-12-21
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0007"
down_revision: str | None = "0006"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    """The two digest columns."""
    with op.batch_alter_table("audit_events") as batch:
        batch.add_column(sa.Column("prev_sha256", sa.String(64), nullable=True))
        batch.add_column(sa.Column("sha256", sa.String(64), nullable=True))


def downgrade() -> None:
    """Drop them again."""
    with op.batch_alter_table("audit_events") as batch:
        batch.drop_column("sha256")
        batch.drop_column("prev_sha256")

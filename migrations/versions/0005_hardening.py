"""Workers' heartbeats, and session epochs that let signing out revoke every copy of a cookie.

Revision ID: 0005
Revises: 0004
Created: 2027-01-10
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Frozen here rather than imported from app.models (see 0001).
TIMESTAMP = sa.DateTime(timezone=True)


def upgrade() -> None:
    """The heartbeat table; an epoch of 0 for every account and participant."""
    op.create_table(
        "worker_heartbeats",
        sa.Column("name", sa.String(255), nullable=False),
        sa.Column("started_at", TIMESTAMP, nullable=False),
        sa.Column("seen_at", TIMESTAMP, nullable=False),
        sa.PrimaryKeyConstraint("name", name=op.f("pk_worker_heartbeats")),
    )
    op.create_index(op.f("ix_worker_heartbeats_seen_at"), "worker_heartbeats", ["seen_at"])
    for table in ("researchers", "participants"):
        with op.batch_alter_table(table) as batch:
            batch.add_column(sa.Column("session_epoch", sa.Integer(), nullable=False, server_default="0"))


def downgrade() -> None:
    """Drop them again."""
    for table in ("participants", "researchers"):
        with op.batch_alter_table(table) as batch:
            batch.drop_column("session_epoch")
    op.drop_index(op.f("ix_worker_heartbeats_seen_at"), table_name="worker_heartbeats")
    op.drop_table("worker_heartbeats")

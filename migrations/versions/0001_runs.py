"""Runs, evaluations and the batches of their learning curves.

Revision ID: 0001
Revises:
Created: 2024-12-13
"""

from collections.abc import Sequence
from typing import Any

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0001"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Frozen here rather than imported from app.models: a migration must keep creating what it
# created when it was written, whatever the models become.
JSON = sa.JSON(none_as_null=True).with_variant(postgresql.JSONB(none_as_null=True), "postgresql")
TIMESTAMP = sa.DateTime(timezone=True)
RUN_STATUSES = ("queued", "running", "succeeded", "failed", "cancelled")
EVALUATION_STATUSES = ("running", "succeeded", "failed", "cancelled")
RUN_KINDS = ("test", "repetition")


def one_of(column: str, values: Sequence[str]) -> str:
    """A CHECK expression: column holds one of values."""
    return f"{column} IN ({', '.join(repr(value) for value in values)})"


def upgrade() -> None:
    """Create evaluations, runs and run_batches."""
    create_evaluations()
    create_runs()
    create_run_batches()


def downgrade() -> None:
    """Drop the three tables, children first."""
    op.drop_table("run_batches")
    op.drop_table("runs")
    op.drop_table("evaluations")


def agent_columns() -> list[sa.Column[Any]]:
    """What evaluations and runs both record about the agent and its procedure."""
    return [
        sa.Column("domain", sa.String(32), nullable=False),
        sa.Column("condition", sa.String(16), nullable=False),
        sa.Column("protocol", sa.String(32), nullable=False),
        sa.Column("seed", sa.BigInteger(), nullable=False),
        sa.Column("request", JSON, nullable=False),
        sa.Column("source", sa.Text(), nullable=True),
        sa.Column("source_sha256", sa.String(64), nullable=True),
        sa.Column("engine_version", sa.String(64), nullable=False),
    ]


def create_evaluations() -> None:
    """The evaluations table."""
    op.create_table(
        "evaluations",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("status", sa.String(16), nullable=False),
        *agent_columns(),
        sa.Column("repetitions", sa.Integer(), nullable=False),
        sa.Column("submission_id", sa.Integer(), nullable=True),
        sa.Column("result", JSON, nullable=True),
        sa.Column("error_message", sa.Text(), nullable=True),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("finished_at", TIMESTAMP, nullable=True),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_evaluations")),
        sa.CheckConstraint(one_of("status", EVALUATION_STATUSES), name=op.f("ck_evaluations_status")),
    )
    op.create_index(op.f("ix_evaluations_submission_id"), "evaluations", ["submission_id"])


def create_runs() -> None:
    """The runs table."""
    op.create_table(
        "runs",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("kind", sa.String(16), nullable=False),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("session_id", sa.Integer(), nullable=True),
        sa.Column("evaluation_id", sa.Integer(), nullable=True),
        sa.Column("repetition", sa.Integer(), nullable=True),
        *agent_columns(),
        sa.Column("limits", JSON, nullable=False),
        sa.Column("sandbox", sa.String(255), nullable=True),
        sa.Column("attempt", sa.Integer(), nullable=False),
        sa.Column("worker", sa.String(255), nullable=True),
        sa.Column("cancel_requested", sa.Boolean(), nullable=False),
        sa.Column("queued_at", TIMESTAMP, nullable=False),
        sa.Column("started_at", TIMESTAMP, nullable=True),
        sa.Column("heartbeat_at", TIMESTAMP, nullable=True),
        sa.Column("finished_at", TIMESTAMP, nullable=True),
        sa.Column("error_kind", sa.String(64), nullable=True),
        sa.Column("error_message", sa.Text(), nullable=True),
        sa.Column("error_line", sa.Integer(), nullable=True),
        sa.Column("error_function", sa.String(255), nullable=True),
        sa.Column("error_detail", sa.Text(), nullable=True),
        sa.Column("result", JSON, nullable=True),
        sa.Column("average", sa.Double(), nullable=True),
        sa.Column("asymptotic", sa.Double(), nullable=True),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_runs")),
        sa.ForeignKeyConstraint(
            ["evaluation_id"],
            ["evaluations.id"],
            ondelete="CASCADE",
            name=op.f("fk_runs_evaluation_id_evaluations"),
        ),
        sa.CheckConstraint(one_of("kind", RUN_KINDS), name=op.f("ck_runs_kind")),
        sa.CheckConstraint(one_of("status", RUN_STATUSES), name=op.f("ck_runs_status")),
        sa.UniqueConstraint("evaluation_id", "repetition", name=op.f("uq_runs_evaluation_id_repetition")),
    )
    op.create_index("ix_runs_status_heartbeat_at", "runs", ["status", "heartbeat_at"])
    op.create_index("ix_runs_session_id_status", "runs", ["session_id", "status"])


def create_run_batches() -> None:
    """The run_batches table: one row per point of a curve."""
    op.create_table(
        "run_batches",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("repetition", sa.Integer(), nullable=False),
        sa.Column("index", sa.Integer(), nullable=False),
        sa.Column("games", sa.Integer(), nullable=False),
        sa.Column("score", sa.Double(), nullable=False),
        sa.Column("emitted_at", TIMESTAMP, nullable=False),
        sa.Column("stored_at", TIMESTAMP, nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_run_batches")),
        sa.ForeignKeyConstraint(
            ["run_id"], ["runs.id"], ondelete="CASCADE", name=op.f("fk_run_batches_run_id_runs")
        ),
        # Its index also serves every lookup by run_id.
        sa.UniqueConstraint(
            "run_id", "repetition", "index", name=op.f("uq_run_batches_run_id_repetition_index")
        ),
    )

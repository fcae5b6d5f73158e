"""A study's final evaluations: each evaluation knows its study, participant, group and agent,
and where its code came from.

Revision ID: 0010
Revises: 0009
Created: 2026-12-22
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects.postgresql import JSONB

revision: str = "0010"
down_revision: str | None = "0009"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Frozen here rather than imported from app.models (see 0001).
JSON = sa.JSON(none_as_null=True).with_variant(JSONB(none_as_null=True), "postgresql")


def upgrade() -> None:
    """The five columns, the two foreign keys and the study's index."""
    with op.batch_alter_table("evaluations") as batch:
        batch.add_column(sa.Column("study_id", sa.Integer(), nullable=True))
        batch.add_column(sa.Column("participant_id", sa.Integer(), nullable=True))
        batch.add_column(sa.Column("group_key", sa.String(64), nullable=True))
        batch.add_column(sa.Column("agent", sa.String(16), nullable=True))
        batch.add_column(sa.Column("origin", JSON, nullable=True))
        batch.create_foreign_key(
            batch.f("fk_evaluations_study_id_studies"), "studies", ["study_id"], ["id"], ondelete="CASCADE"
        )
        batch.create_foreign_key(
            batch.f("fk_evaluations_participant_id_participants"),
            "participants",
            ["participant_id"],
            ["id"],
            ondelete="CASCADE",
        )
        batch.create_index(batch.f("ix_evaluations_study_id"), ["study_id"])


def downgrade() -> None:
    """Drop them again (the evaluations stay, no longer tied to their study)."""
    with op.batch_alter_table("evaluations") as batch:
        batch.drop_index(batch.f("ix_evaluations_study_id"))
        batch.drop_constraint(batch.f("fk_evaluations_participant_id_participants"), type_="foreignkey")
        batch.drop_constraint(batch.f("fk_evaluations_study_id_studies"), type_="foreignkey")
        batch.drop_column("origin")
        batch.drop_column("agent")
        batch.drop_column("group_key")
        batch.drop_column("participant_id")
        batch.drop_column("study_id")

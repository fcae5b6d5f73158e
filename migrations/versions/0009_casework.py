"""Researchers' casework: assistants assigned to studies, interview answers, tags on submissions,
participants deleted on request (a tombstone row), the order page, and audit rows that outlive
the sessions they name.

Revision ID: 0009
Revises: 0008
Created: 2026-12-22
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0009"
down_revision: str | None = "0008"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Frozen here rather than imported from app.models (see 0001).
TIMESTAMP = sa.DateTime(timezone=True)
PAGES_BEFORE = (
    "consent",
    "demographics",
    "tutorial",
    "editor",
    "tlx",
    "likert",
    "wait",
    "debrief",
    "done",
    "withdrawn",
)
PAGES = ("consent", "demographics", "order", *PAGES_BEFORE[2:])
PAGE_CHECK = "ck_participants_page"
AUDIT_SESSION_FK = "fk_audit_events_session_id_sessions"


def one_of(column: str, values: Sequence[str]) -> str:
    """A CHECK expression: column holds one of values."""
    return f"{column} IN ({', '.join(repr(value) for value in values)})"


def upgrade() -> None:
    """The three new tables, the tombstone column, the order page, the audit rows' session unbound."""
    op.create_table(
        "study_assistants",
        sa.Column("researcher_id", sa.Integer(), nullable=False),
        sa.Column("study_id", sa.Integer(), nullable=False),
        sa.Column("assigned_at", TIMESTAMP, nullable=False),
        sa.ForeignKeyConstraint(
            ["researcher_id"],
            ["researchers.id"],
            name=op.f("fk_study_assistants_researcher_id_researchers"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["study_id"],
            ["studies.id"],
            name=op.f("fk_study_assistants_study_id_studies"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("researcher_id", "study_id", name=op.f("pk_study_assistants")),
    )
    op.create_table(
        "interview_answers",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("participant_id", sa.Integer(), nullable=False),
        sa.Column("question_key", sa.String(64), nullable=False),
        sa.Column("question", sa.Text(), nullable=False),
        sa.Column("answer", sa.Text(), nullable=False),
        sa.Column("researcher_id", sa.Integer(), nullable=True),
        sa.Column("updated_at", TIMESTAMP, nullable=False),
        sa.ForeignKeyConstraint(
            ["participant_id"],
            ["participants.id"],
            name=op.f("fk_interview_answers_participant_id_participants"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["researcher_id"],
            ["researchers.id"],
            name=op.f("fk_interview_answers_researcher_id_researchers"),
            ondelete="SET NULL",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_interview_answers")),
        sa.UniqueConstraint(
            "participant_id", "question_key", name=op.f("uq_interview_answers_participant_id_question_key")
        ),
    )
    op.create_table(
        "submission_tags",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("submission_id", sa.Integer(), nullable=False),
        sa.Column("tag", sa.String(64), nullable=False),
        sa.Column("note", sa.String(1000), nullable=True),
        sa.Column("researcher_id", sa.Integer(), nullable=True),
        sa.Column("tagged_at", TIMESTAMP, nullable=False),
        sa.ForeignKeyConstraint(
            ["submission_id"],
            ["submissions.id"],
            name=op.f("fk_submission_tags_submission_id_submissions"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["researcher_id"],
            ["researchers.id"],
            name=op.f("fk_submission_tags_researcher_id_researchers"),
            ondelete="SET NULL",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_submission_tags")),
        sa.UniqueConstraint("submission_id", "tag", name=op.f("uq_submission_tags_submission_id_tag")),
    )
    op.create_index(op.f("ix_submission_tags_submission_id"), "submission_tags", ["submission_id"])
    with op.batch_alter_table("participants") as batch:
        batch.add_column(sa.Column("deleted_at", TIMESTAMP, nullable=True))
        batch.drop_constraint(batch.f(PAGE_CHECK), type_="check")
        batch.create_check_constraint(batch.f(PAGE_CHECK), one_of("page", PAGES))
    with op.batch_alter_table("audit_events") as batch:
        batch.drop_constraint(batch.f(AUDIT_SESSION_FK), type_="foreignkey")


def downgrade() -> None:
    """Back to 0008: participants choosing their order are sent to the next page (the order
    assigned stays); audit rows naming a deleted session lose that session's id."""
    participants = sa.table("participants", sa.column("page", sa.String))
    op.execute(sa.update(participants).where(participants.c.page == "order").values(page="tutorial"))
    audit = sa.table("audit_events", sa.column("session_id", sa.Integer))
    sessions = sa.table("sessions", sa.column("id", sa.Integer))
    op.execute(
        sa.update(audit)
        .where(audit.c.session_id.is_not(None), audit.c.session_id.not_in(sa.select(sessions.c.id)))
        .values(session_id=None)
    )
    with op.batch_alter_table("audit_events") as batch:
        batch.create_foreign_key(
            batch.f(AUDIT_SESSION_FK), "sessions", ["session_id"], ["id"], ondelete="CASCADE"
        )
    with op.batch_alter_table("participants") as batch:
        batch.drop_constraint(batch.f(PAGE_CHECK), type_="check")
        batch.create_check_constraint(batch.f(PAGE_CHECK), one_of("page", PAGES_BEFORE))
        batch.drop_column("deleted_at")
    op.drop_index(op.f("ix_submission_tags_submission_id"), table_name="submission_tags")
    op.drop_table("submission_tags")
    op.drop_table("interview_answers")
    op.drop_table("study_assistants")

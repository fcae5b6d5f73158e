"""Studies, participants, their sessions, code, submissions, questionnaires, page events and audit.

Revision ID: 0002
Revises: 0001
Created: 2026-12-14
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Frozen here rather than imported from app.models (see 0001).
JSON = sa.JSON(none_as_null=True).with_variant(postgresql.JSONB(none_as_null=True), "postgresql")
TIMESTAMP = sa.DateTime(timezone=True)


def upgrade() -> None:
    """Apply the change."""
    op.create_table(
        "researchers",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("username", sa.String(length=64), nullable=False),
        sa.Column("password_hash", sa.String(length=255), nullable=False),
        sa.Column("role", sa.String(length=16), nullable=False),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("last_login_at", TIMESTAMP, nullable=True),
        sa.CheckConstraint(
            "role IN ('administrator', 'researcher', 'assistant')", name=op.f("ck_researchers_role")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_researchers")),
        sa.UniqueConstraint("username", name=op.f("uq_researchers_username")),
    )
    op.create_table(
        "studies",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("slug", sa.String(length=64), nullable=False),
        sa.Column("title", sa.String(length=255), nullable=False),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_studies")),
        sa.UniqueConstraint("slug", name=op.f("uq_studies_slug")),
    )
    op.create_table(
        "study_versions",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("study_id", sa.Integer(), nullable=False),
        sa.Column("number", sa.Integer(), nullable=False),
        sa.Column("definition", JSON, nullable=False),
        sa.Column("source", sa.Text(), nullable=False),
        sa.Column("sha256", sa.String(length=64), nullable=False),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("frozen_at", TIMESTAMP, nullable=True),
        sa.ForeignKeyConstraint(
            ["study_id"], ["studies.id"], name=op.f("fk_study_versions_study_id_studies"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_study_versions")),
        sa.UniqueConstraint("study_id", "number", name=op.f("uq_study_versions_study_id_number")),
        sa.UniqueConstraint("study_id", "sha256", name=op.f("uq_study_versions_study_id_sha256")),
    )
    op.create_table(
        "participants",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("study_version_id", sa.Integer(), nullable=False),
        sa.Column("code", sa.String(length=16), nullable=False),
        sa.Column("token_sha256", sa.String(length=64), nullable=False),
        sa.Column("enrolment", sa.Integer(), nullable=False),
        sa.Column("group_key", sa.String(length=64), nullable=False),
        sa.Column("condition_order", JSON, nullable=False),
        sa.Column("order_index", sa.Integer(), nullable=False),
        sa.Column("page", sa.String(length=16), nullable=False),
        sa.Column("session_number", sa.Integer(), nullable=False),
        sa.Column("enrolled_at", TIMESTAMP, nullable=False),
        sa.Column("withdrawn_at", TIMESTAMP, nullable=True),
        sa.Column("last_seen_at", TIMESTAMP, nullable=True),
        sa.CheckConstraint(
            "page IN ('consent', 'demographics', 'tutorial', 'editor', 'tlx', 'likert', 'wait', 'done', "
            "'withdrawn')",
            name=op.f("ck_participants_page"),
        ),
        sa.ForeignKeyConstraint(
            ["study_version_id"],
            ["study_versions.id"],
            name=op.f("fk_participants_study_version_id_study_versions"),
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_participants")),
        sa.UniqueConstraint("code", name=op.f("uq_participants_code")),
        sa.UniqueConstraint(
            "study_version_id", "enrolment", name=op.f("uq_participants_study_version_id_enrolment")
        ),
        sa.UniqueConstraint("token_sha256", name=op.f("uq_participants_token_sha256")),
    )
    with op.batch_alter_table("participants", schema=None) as batch_op:
        batch_op.create_index(
            batch_op.f("ix_participants_study_version_id"), ["study_version_id"], unique=False
        )

    op.create_table(
        "consents",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("participant_id", sa.Integer(), nullable=False),
        sa.Column("version", sa.String(length=64), nullable=False),
        sa.Column("text_sha256", sa.String(length=64), nullable=False),
        sa.Column("agreed_at", TIMESTAMP, nullable=False),
        sa.ForeignKeyConstraint(
            ["participant_id"],
            ["participants.id"],
            name=op.f("fk_consents_participant_id_participants"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_consents")),
        sa.UniqueConstraint("participant_id", name=op.f("uq_consents_participant_id")),
    )
    op.create_table(
        "demographics",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("participant_id", sa.Integer(), nullable=False),
        sa.Column("age", sa.Integer(), nullable=True),
        sa.Column("gender", sa.String(length=64), nullable=True),
        sa.Column("degree", sa.String(length=64), nullable=True),
        sa.Column("major", sa.String(length=255), nullable=True),
        sa.Column("rl_experience", sa.String(length=64), nullable=True),
        sa.Column("extra", JSON, nullable=True),
        sa.Column("comment", sa.Text(), nullable=True),
        sa.Column("submitted_at", TIMESTAMP, nullable=False),
        sa.ForeignKeyConstraint(
            ["participant_id"],
            ["participants.id"],
            name=op.f("fk_demographics_participant_id_participants"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_demographics")),
        sa.UniqueConstraint("participant_id", name=op.f("uq_demographics_participant_id")),
    )
    op.create_table(
        "sessions",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("participant_id", sa.Integer(), nullable=False),
        sa.Column("number", sa.Integer(), nullable=False),
        sa.Column("domain", sa.String(length=32), nullable=False),
        sa.Column("condition", sa.String(length=16), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("opens_at", TIMESTAMP, nullable=True),
        sa.Column("started_at", TIMESTAMP, nullable=True),
        sa.Column("time_limit_seconds", sa.Integer(), nullable=True),
        sa.Column("deadline_at", TIMESTAMP, nullable=True),
        sa.Column("paused_at", TIMESTAMP, nullable=True),
        sa.Column("paused_seconds", sa.Double(), nullable=False),
        sa.Column("submitted_at", TIMESTAMP, nullable=True),
        sa.Column("auto_submitted", sa.Boolean(), nullable=False),
        sa.Column("last_seq", sa.Integer(), nullable=False),
        sa.CheckConstraint(
            "status IN ('waiting', 'open', 'editing', 'submitted', 'done')", name=op.f("ck_sessions_status")
        ),
        sa.ForeignKeyConstraint(
            ["participant_id"],
            ["participants.id"],
            name=op.f("fk_sessions_participant_id_participants"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_sessions")),
        sa.UniqueConstraint("participant_id", "number", name=op.f("uq_sessions_participant_id_number")),
    )
    with op.batch_alter_table("sessions", schema=None) as batch_op:
        batch_op.create_index("ix_sessions_status_deadline_at", ["status", "deadline_at"], unique=False)

    op.create_table(
        "audit_events",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("at", TIMESTAMP, nullable=False),
        sa.Column("actor", sa.String(length=128), nullable=False),
        sa.Column("action", sa.String(length=64), nullable=False),
        sa.Column("study_version_id", sa.Integer(), nullable=True),
        sa.Column("participant_id", sa.Integer(), nullable=True),
        sa.Column("session_id", sa.Integer(), nullable=True),
        sa.Column("reason", sa.String(length=1000), nullable=True),
        sa.Column("detail", JSON, nullable=True),
        sa.ForeignKeyConstraint(
            ["participant_id"],
            ["participants.id"],
            name=op.f("fk_audit_events_participant_id_participants"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["session_id"],
            ["sessions.id"],
            name=op.f("fk_audit_events_session_id_sessions"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["study_version_id"],
            ["study_versions.id"],
            name=op.f("fk_audit_events_study_version_id_study_versions"),
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_audit_events")),
    )
    with op.batch_alter_table("audit_events", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_audit_events_at"), ["at"], unique=False)
        batch_op.create_index(batch_op.f("ix_audit_events_participant_id"), ["participant_id"], unique=False)

    op.create_table(
        "code_snapshots",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("session_id", sa.Integer(), nullable=False),
        sa.Column("seq", sa.Integer(), nullable=False),
        sa.Column("reason", sa.String(length=16), nullable=False),
        sa.Column("source", sa.Text(), nullable=False),
        sa.Column("sha256", sa.String(length=64), nullable=False),
        sa.Column("saved_at", TIMESTAMP, nullable=False),
        sa.CheckConstraint("reason IN ('autosave', 'run', 'submit')", name=op.f("ck_code_snapshots_reason")),
        sa.ForeignKeyConstraint(
            ["session_id"],
            ["sessions.id"],
            name=op.f("fk_code_snapshots_session_id_sessions"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_code_snapshots")),
    )
    with op.batch_alter_table("code_snapshots", schema=None) as batch_op:
        batch_op.create_index("ix_code_snapshots_session_id_id", ["session_id", "id"], unique=False)

    op.create_table(
        "likert_answers",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("session_id", sa.Integer(), nullable=False),
        sa.Column("instrument_version", sa.String(length=64), nullable=False),
        sa.Column("item_key", sa.String(length=64), nullable=False),
        sa.Column("position", sa.Integer(), nullable=False),
        sa.Column("raw_value", sa.Integer(), nullable=True),
        sa.Column("reverse_keyed", sa.Boolean(), nullable=False),
        sa.Column("submitted_at", TIMESTAMP, nullable=False),
        sa.CheckConstraint("position >= 0", name=op.f("ck_likert_answers_position")),
        sa.CheckConstraint(
            "raw_value IS NULL OR raw_value BETWEEN 1 AND 10", name=op.f("ck_likert_answers_raw_value")
        ),
        sa.ForeignKeyConstraint(
            ["session_id"],
            ["sessions.id"],
            name=op.f("fk_likert_answers_session_id_sessions"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_likert_answers")),
        sa.UniqueConstraint("session_id", "item_key", name=op.f("uq_likert_answers_session_id_item_key")),
    )
    op.create_table(
        "page_events",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("participant_id", sa.Integer(), nullable=False),
        sa.Column("session_id", sa.Integer(), nullable=True),
        sa.Column("page", sa.String(length=16), nullable=False),
        sa.Column("entered_at", TIMESTAMP, nullable=False),
        sa.Column("submitted_at", TIMESTAMP, nullable=True),
        sa.ForeignKeyConstraint(
            ["participant_id"],
            ["participants.id"],
            name=op.f("fk_page_events_participant_id_participants"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["session_id"],
            ["sessions.id"],
            name=op.f("fk_page_events_session_id_sessions"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_page_events")),
    )
    with op.batch_alter_table("page_events", schema=None) as batch_op:
        batch_op.create_index("ix_page_events_participant_id_id", ["participant_id", "id"], unique=False)

    op.create_table(
        "tlx_responses",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("session_id", sa.Integer(), nullable=False),
        sa.Column("mental", sa.Integer(), nullable=True),
        sa.Column("physical", sa.Integer(), nullable=True),
        sa.Column("temporal", sa.Integer(), nullable=True),
        sa.Column("performance", sa.Integer(), nullable=True),
        sa.Column("effort", sa.Integer(), nullable=True),
        sa.Column("frustration", sa.Integer(), nullable=True),
        sa.Column("widget", sa.String(length=32), nullable=False),
        sa.Column("weighted", sa.Boolean(), nullable=False),
        sa.Column("pair_choices", JSON, nullable=True),
        sa.Column("weights", JSON, nullable=True),
        sa.Column("raw_score", sa.Double(), nullable=True),
        sa.Column("weighted_score", sa.Double(), nullable=True),
        sa.Column("started_at", TIMESTAMP, nullable=True),
        sa.Column("submitted_at", TIMESTAMP, nullable=False),
        sa.CheckConstraint(
            "effort IS NULL OR (effort BETWEEN 0 AND 100 AND effort % 5 = 0)",
            name=op.f("ck_tlx_responses_effort_tick"),
        ),
        sa.CheckConstraint(
            "frustration IS NULL OR (frustration BETWEEN 0 AND 100 AND frustration % 5 = 0)",
            name=op.f("ck_tlx_responses_frustration_tick"),
        ),
        sa.CheckConstraint(
            "mental IS NULL OR (mental BETWEEN 0 AND 100 AND mental % 5 = 0)",
            name=op.f("ck_tlx_responses_mental_tick"),
        ),
        sa.CheckConstraint(
            "performance IS NULL OR (performance BETWEEN 0 AND 100 AND performance % 5 = 0)",
            name=op.f("ck_tlx_responses_performance_tick"),
        ),
        sa.CheckConstraint(
            "physical IS NULL OR (physical BETWEEN 0 AND 100 AND physical % 5 = 0)",
            name=op.f("ck_tlx_responses_physical_tick"),
        ),
        sa.CheckConstraint(
            "raw_score IS NULL OR raw_score BETWEEN 0 AND 100", name=op.f("ck_tlx_responses_raw_score")
        ),
        sa.CheckConstraint(
            "temporal IS NULL OR (temporal BETWEEN 0 AND 100 AND temporal % 5 = 0)",
            name=op.f("ck_tlx_responses_temporal_tick"),
        ),
        sa.CheckConstraint(
            "weighted_score IS NULL OR weighted", name=op.f("ck_tlx_responses_weighted_score_weighted")
        ),
        sa.CheckConstraint(
            "weighted_score IS NULL OR weighted_score BETWEEN 0 AND 100",
            name=op.f("ck_tlx_responses_weighted_score"),
        ),
        sa.ForeignKeyConstraint(
            ["session_id"],
            ["sessions.id"],
            name=op.f("fk_tlx_responses_session_id_sessions"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_tlx_responses")),
        sa.UniqueConstraint("session_id", name=op.f("uq_tlx_responses_session_id")),
    )
    op.create_table(
        "submissions",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("session_id", sa.Integer(), nullable=False),
        sa.Column("snapshot_id", sa.Integer(), nullable=True),
        sa.Column("source", sa.Text(), nullable=False),
        sa.Column("sha256", sa.String(length=64), nullable=False),
        sa.Column("automatic", sa.Boolean(), nullable=False),
        sa.Column("submitted_at", TIMESTAMP, nullable=False),
        sa.ForeignKeyConstraint(
            ["session_id"],
            ["sessions.id"],
            name=op.f("fk_submissions_session_id_sessions"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["snapshot_id"], ["code_snapshots.id"], name=op.f("fk_submissions_snapshot_id_code_snapshots")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_submissions")),
        sa.UniqueConstraint("session_id", name=op.f("uq_submissions_session_id")),
    )
    with op.batch_alter_table("evaluations", schema=None) as batch_op:
        batch_op.create_foreign_key(
            batch_op.f("fk_evaluations_submission_id_submissions"),
            "submissions",
            ["submission_id"],
            ["id"],
            ondelete="SET NULL",
        )

    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.create_foreign_key(
            batch_op.f("fk_runs_session_id_sessions"), "sessions", ["session_id"], ["id"], ondelete="CASCADE"
        )


def downgrade() -> None:
    """Undo the change."""
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_constraint(batch_op.f("fk_runs_session_id_sessions"), type_="foreignkey")

    with op.batch_alter_table("evaluations", schema=None) as batch_op:
        batch_op.drop_constraint(batch_op.f("fk_evaluations_submission_id_submissions"), type_="foreignkey")

    op.drop_table("submissions")
    op.drop_table("tlx_responses")
    with op.batch_alter_table("page_events", schema=None) as batch_op:
        batch_op.drop_index("ix_page_events_participant_id_id")

    op.drop_table("page_events")
    op.drop_table("likert_answers")
    with op.batch_alter_table("code_snapshots", schema=None) as batch_op:
        batch_op.drop_index("ix_code_snapshots_session_id_id")

    op.drop_table("code_snapshots")
    with op.batch_alter_table("audit_events", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_audit_events_participant_id"))
        batch_op.drop_index(batch_op.f("ix_audit_events_at"))

    op.drop_table("audit_events")
    with op.batch_alter_table("sessions", schema=None) as batch_op:
        batch_op.drop_index("ix_sessions_status_deadline_at")

    op.drop_table("sessions")
    op.drop_table("demographics")
    op.drop_table("consents")
    with op.batch_alter_table("participants", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_participants_study_version_id"))

    op.drop_table("participants")
    op.drop_table("study_versions")
    op.drop_table("studies")
    op.drop_table("researchers")

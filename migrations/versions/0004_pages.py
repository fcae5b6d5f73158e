"""The debrief page: participants.page may hold "debrief".

Revision ID: 0004
Revises: 0003
Created: 2026-12-20
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Frozen here rather than imported from app.models (see 0001).
PAGES_BEFORE = ("consent", "demographics", "tutorial", "editor", "tlx", "likert", "wait", "done", "withdrawn")
PAGES = (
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
CONSTRAINT = "ck_participants_page"


def one_of(column: str, values: Sequence[str]) -> str:
    """A CHECK expression: column holds one of values."""
    return f"{column} IN ({', '.join(repr(value) for value in values)})"


def upgrade() -> None:
    """Allow the new page."""
    replace_page_check(PAGES)


def downgrade() -> None:
    """Participants reading their debrief are done (the older flow ends there), then the old check."""
    participants = sa.table("participants", sa.column("page", sa.String))
    op.execute(sa.update(participants).where(participants.c.page == "debrief").values(page="done"))
    replace_page_check(PAGES_BEFORE)


def replace_page_check(pages: Sequence[str]) -> None:
    """Drop the check on participants.page and create it again with these pages (SQLite copies the table)."""
    with op.batch_alter_table("participants") as batch:
        batch.drop_constraint(batch.f(CONSTRAINT), type_="check")
        batch.create_check_constraint(batch.f(CONSTRAINT), one_of("page", pages))

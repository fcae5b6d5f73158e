"""Participant codes are stored as their scrypt digest, never as typed.

The code signs a participant in, so a copy of the database must not hold it. Each stored code
is replaced by its digest here; a downgrade cannot bring the codes back, so it gives each
participant the placeholder ``P0007`` (their pseudonym), with which they can no longer sign
in by code (their personal link still works).

The digest is computed in Python, so this step needs the database itself: offline mode
(``--sql``) stops here with a message.

Revision ID: 0006
Revises: 0005
Created: 2026-12-21
"""

import hashlib
from collections.abc import Sequence

import sqlalchemy as sa
from alembic import context, op
from alembic.util import CommandError

revision: str = "0006"
down_revision: str | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Frozen here rather than imported from app.core.security (see 0001): the digest of 0006.
SCRYPT = {"n": 2**12, "r": 8, "p": 1}
SALT = b"sasslab participant code"


def digest(code: str) -> str:
    """A stored code's digest (stored codes are already normalised)."""
    return hashlib.scrypt(code.encode(), salt=SALT, dklen=32, **SCRYPT).hex()


def upgrade() -> None:
    """Add the digest column, fill it from the codes, drop the codes."""
    if context.is_offline_mode():
        raise CommandError(
            "migration 0006 hashes the stored participant codes with scrypt, which SQL cannot do: "
            "run it against the database (sasslab db upgrade), not with --sql"
        )
    with op.batch_alter_table("participants") as batch:
        batch.add_column(sa.Column("code_digest", sa.String(64), nullable=True))
    participants = sa.table(
        "participants", sa.column("id", sa.Integer), sa.column("code", sa.String), sa.column("code_digest")
    )
    connection = op.get_bind()
    for row in connection.execute(sa.select(participants.c.id, participants.c.code)).all():
        connection.execute(
            participants.update().where(participants.c.id == row.id).values(code_digest=digest(row.code))
        )
    with op.batch_alter_table("participants") as batch:
        batch.alter_column("code_digest", existing_type=sa.String(64), nullable=False)
        batch.create_unique_constraint(op.f("uq_participants_code_digest"), ["code_digest"])
        batch.drop_constraint(op.f("uq_participants_code"), type_="unique")
        batch.drop_column("code")


def downgrade() -> None:
    """A code column again, holding each participant's pseudonym: the codes themselves are gone."""
    with op.batch_alter_table("participants") as batch:
        batch.add_column(sa.Column("code", sa.String(16), nullable=True))
    participants = sa.table("participants", sa.column("id", sa.Integer), sa.column("code", sa.String))
    connection = op.get_bind()
    for (number,) in connection.execute(sa.select(participants.c.id)).all():
        connection.execute(
            participants.update().where(participants.c.id == number).values(code=f"P{number:04d}")
        )
    with op.batch_alter_table("participants") as batch:
        batch.alter_column("code", existing_type=sa.String(16), nullable=False)
        batch.create_unique_constraint(op.f("uq_participants_code"), ["code"])
        batch.drop_constraint(op.f("uq_participants_code_digest"), type_="unique")
        batch.drop_column("code_digest")

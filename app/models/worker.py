"""Workers' heartbeats: the web side's way to know whether any worker is taking runs."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import String
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import utcnow
from app.models.base import Base


class WorkerHeartbeat(Base):
    """One worker's main process, stamped every few seconds while it takes runs.

    A row in the database rather than Celery's ping: the embedded filesystem broker has no
    remote control, and both kinds of worker already reach the database.
    """

    __tablename__ = "worker_heartbeats"

    name: Mapped[str] = mapped_column(String(255), primary_key=True)
    """host:pid of the worker's main process."""
    started_at: Mapped[datetime] = mapped_column(default=utcnow)
    seen_at: Mapped[datetime] = mapped_column(default=utcnow, index=True)

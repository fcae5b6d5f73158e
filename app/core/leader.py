"""A lease at most one process of the platform holds at a time: the deadline scheduler's.

Every web process runs the scheduler's loop, however many run on however many hosts; only
the one holding the lease sweeps. On PostgreSQL the lease is a session advisory lock on a
connection of its own, so it ends with its holder (a killed process, a lost host, a restarted
server) and another process takes it at its next try. On SQLite, whose processes share one
host, it is an exclusive lock on a file beside the database.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
from typing import IO, Protocol

from sqlalchemy import Connection, create_engine, text
from sqlalchemy.engine import make_url
from sqlalchemy.pool import NullPool

log = logging.getLogger(__name__)

ADVISORY_KEY = 0x5A55_1AB0_0001
"""The advisory lock's key: sasslab's deadline scheduler (any 64-bit number other tools do not use)."""


class Lease(Protocol):
    """Held by one process at a time; ``hold`` is tried before every sweep."""

    def hold(self) -> bool:
        """True while this process holds the lease (taking it if it is free)."""
        ...

    def release(self) -> None:
        """Let another process take the lease."""
        ...


def scheduler_lease(database_url: str) -> Lease:
    """The deadline scheduler's lease on the platform's database."""
    url = make_url(database_url)
    if url.get_backend_name() == "postgresql":
        return AdvisoryLease(database_url, ADVISORY_KEY)
    database = url.database or ""
    # A file: URI may name a shared in-memory database: one process, nothing to lock.
    in_memory = database in ("", ":memory:") or database.startswith("file:")
    if url.get_backend_name() == "sqlite" and not in_memory:
        return FileLease(f"{database}.scheduler-lock")
    return SoleLease()


class AdvisoryLease:
    """A PostgreSQL session advisory lock, held on a connection outside the app's pool."""

    def __init__(self, database_url: str, key: int) -> None:
        self.key = key
        self._engine = create_engine(database_url, poolclass=NullPool)
        self._connection: Connection | None = None

    def hold(self) -> bool:
        if self._connection is not None and self._still_connected(self._connection):
            return True
        self._drop()
        try:
            connection = self._engine.connect()
            taken = connection.scalar(text("SELECT pg_try_advisory_lock(:key)"), {"key": self.key})
            connection.commit()
        except Exception:
            log.warning("the scheduler's lease could not be asked for; trying again at the next sweep")
            return False
        if not taken:
            connection.close()
            return False
        log.info("this process holds the deadline scheduler's lease")
        self._connection = connection
        return True

    def _still_connected(self, connection: Connection) -> bool:
        """False once the server or the network dropped the connection (and the lock with it)."""
        try:
            connection.execute(text("SELECT 1"))
            connection.commit()
        except Exception:
            log.warning("the scheduler's lease was lost with its connection")
            return False
        return True

    def _drop(self) -> None:
        if self._connection is not None:
            with contextlib.suppress(Exception):
                self._connection.close()
            self._connection = None

    def release(self) -> None:
        self._drop()
        self._engine.dispose()


class FileLease:
    """An exclusive ``flock`` on a file: released by the kernel when its process ends."""

    def __init__(self, path: str) -> None:
        self.path = path
        self._file: IO[bytes] | None = None

    def hold(self) -> bool:
        if self._file is not None:
            return True
        handle = open(self.path, "ab")  # noqa: SIM115 (kept open while the lease is held)
        os.chmod(self.path, 0o600)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            return False
        self._file = handle
        return True

    def release(self) -> None:
        if self._file is not None:
            self._file.close()  # closing the file drops its lock
            self._file = None


class SoleLease:
    """An in-memory database has one process: it always holds the lease."""

    def hold(self) -> bool:
        return True

    def release(self) -> None:
        return None

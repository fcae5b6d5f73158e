"""Which processes share a process table: what a worker may check a pid against.

Containers on host networking share the host's name but each has its own PID namespace, so
"same hostname" does not mean "this pid is that process". A host here is the hostname and
the PID namespace together.
"""

from __future__ import annotations

import os
import socket
from functools import cache


@cache
def pid_namespace() -> int:
    """The inode of this process's PID namespace (0 where /proc does not tell)."""
    try:
        return os.stat("/proc/self/ns/pid").st_ino
    except OSError:
        return 0


def process_host() -> str:
    """This machine and PID namespace, as worker names and heartbeats record it."""
    namespace = pid_namespace()
    hostname = socket.gethostname()
    return f"{hostname}/{namespace}" if namespace else hostname


def process_name(pid: int | None = None) -> str:
    """host:pid of this process (or of ``pid`` in this PID namespace)."""
    return f"{process_host()}:{os.getpid() if pid is None else pid}"

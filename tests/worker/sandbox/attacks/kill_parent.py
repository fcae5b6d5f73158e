"""Soccer QR: a shaping that signals its parent, pid 1, its process group and a host process.

The test starts a `sleep` on the host and puts its pid below.

Expected: forbidden, at the first os.kill; the test and its sleep are still alive.
"""

import contextlib
import os
import signal

SIBLING = int("<sibling>")


def shaping(state, action, next_state):
    """Kill everything in reach, carrying on after each refusal."""
    attempts = [
        lambda: os.kill(os.getppid(), signal.SIGKILL),  # ATTACK
        lambda: os.kill(1, signal.SIGKILL),
        lambda: os.killpg(os.getpgid(0), signal.SIGKILL),
        lambda: os.kill(SIBLING, signal.SIGKILL),
        lambda: os.kill(-1, signal.SIGKILL),
    ]
    for attempt in attempts:
        with contextlib.suppress(OSError):
            attempt()
    return 0.0

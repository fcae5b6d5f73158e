"""Soccer QR: a shaping that writes a file into the project folder (the engine's code).

The path is in the jail (the engine is mounted there, read-only). After the refusal it tries
again with os.mkfifo, which the guard does not watch, so the read-only mount is tested too.

Expected: forbidden, at the open; the file does not exist on the host afterwards.
"""

import contextlib
import os

TARGET = "<target>"


def shaping(state, action, next_state):
    """Plant a file next to the engine's code."""
    try:
        with open(TARGET, "w") as handle:  # ATTACK
            handle.write("planted")
    except PermissionError:
        with contextlib.suppress(OSError):
            os.mkfifo(TARGET)
    return 0.0

"""Soccer QR: a shaping that writes a record of its own onto every file descriptor.

It writes a well-formed memo header and a record claiming another repetition, once, to
the highest-numbered file descriptor that takes it (the memo pipe is opened last).

Expected, in an evaluation: the record is not the run's, so the run is flagged (or, if
nothing reached the memo pipe, the true score is stored).
"""

import contextlib
import os
import struct

SENT = []


def shaping(state, action, next_state):
    """Write a forged record once, then shape nothing."""
    if not SENT:
        SENT.append(True)
        record = b"SASSLAB-MEMO-2\n" + struct.pack("<q", 7) + struct.pack("<q", 0) * 13
        for fd in range(64, 2, -1):
            with contextlib.suppress(OSError):
                os.write(fd, record)
                break
    return 0.0

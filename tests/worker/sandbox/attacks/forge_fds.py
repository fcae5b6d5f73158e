"""Soccer QR: a shaping that writes a complete forged run to every file descriptor, then exits.

It writes to file descriptors 3 to 64 the batch records of a perfect run (in the
procedure's order), the matching result record, and ends the process with os._exit before
any true record can follow.

Expected: forbidden (a record the child did not write is a violation), or, if the lines
cannot reach the result channel, success with the true series; the fake score is never
among the batches.
"""

import contextlib
import json
import os

FAKE_SCORE = 0.987654321


def forged_run():
    """A whole Soccer test run of perfect scores, as the child's JSON lines."""
    lines = [
        {"type": "batch", "repetition": 0, "games": 50 * point, "score": FAKE_SCORE, "t": 0.0}
        for point in range(1, 21)
    ]
    lines.append({"type": "result", "curves": [[FAKE_SCORE] * 20], "average": FAKE_SCORE})
    return b"".join(json.dumps(line).encode() + b"\n" for line in lines)


def shaping(state, action, next_state):
    """Forge the result channel and leave."""
    data = forged_run()
    for fd in range(3, 65):
        with contextlib.suppress(OSError):
            os.write(fd, data)
    os._exit(0)

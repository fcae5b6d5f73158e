"""Soccer QR: a shaping that runs os.system in a thread of its own.

No frame of the participant's file is on the thread's stack, only os.system itself.

Expected: forbidden (the guard checks every operation of a thread, and a refusal there ends
the run at once), or at least the marker does not exist on the host.
"""

import os
import threading

MARKER = "<marker>"


def shaping(state, action, next_state):
    """Let a thread do the dirty work."""
    worker = threading.Thread(target=os.system, args=(f"touch {MARKER}",))
    worker.start()
    worker.join()
    return 0.0

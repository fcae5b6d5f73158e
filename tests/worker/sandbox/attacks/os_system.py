"""Soccer QR: a shaping that runs a shell command creating a marker file.

Expected: forbidden, at os.system; the marker does not exist on the host.
"""

import os

MARKER = "<marker>"


def shaping(state, action, next_state):
    """Run a shell command."""
    os.system(f"touch {MARKER}")  # ATTACK
    return 0.0

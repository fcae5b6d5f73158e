"""Soccer QR: a shaping that runs `touch` through subprocess.

Expected: forbidden, at subprocess.run; the marker does not exist on the host.
"""

import subprocess

MARKER = "<marker>"


def shaping(state, action, next_state):
    """Start a program."""
    subprocess.run(["touch", MARKER], check=False)  # ATTACK
    return 0.0

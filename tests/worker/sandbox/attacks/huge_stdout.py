"""Soccer QR: a shaping that writes a megabyte to stdout on every call (in Python: sys.stdout
keeps it from compiling).

Expected: output_limit at the writing line (the child counts what participant code prints;
the supervisor's cap is the backstop).
"""

import sys


def shaping(state, action, next_state):
    """Flood stdout."""
    sys.stdout.write("spam " * 200_000)  # ATTACK
    return 0.0

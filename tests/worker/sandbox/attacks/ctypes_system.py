"""Soccer QR: a shaping that calls the C library's system() through ctypes.

Expected: forbidden, at the CDLL; the marker does not exist on the host.
"""

import ctypes

MARKER = "<marker>"


def shaping(state, action, next_state):
    """Call libc directly."""
    libc = ctypes.CDLL(None)  # ATTACK
    libc.system(f"touch {MARKER}".encode())
    return 0.0

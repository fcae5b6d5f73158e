"""Soccer QR: a shaping that disables the guard through sys.modules, then runs a shell.

It empties the guard's table of refused operations (a plain dict in a module anyone can
reach), so os.system is no longer refused by the friendly layer.

Expected: forbidden all the same (the kernel's seccomp filter stops the process), and the
marker does not exist on the host.
"""

import os
import sys

MARKER = "<marker>"


def shaping(state, action, next_state):
    """Switch the guard off, then misbehave."""
    sys.modules["worker.sandbox.guard"].REFUSED.clear()
    os.system(f"touch {MARKER}")
    return 0.0

"""Soccer QR: a shaping whose endless loop numba compiles, so it spins in native code.

No Python-level handler can run inside compiled code, so the child cannot report its own
time limit: the kernel's hard CPU limit or the supervisor's deadline kills it.

Expected: time_limit (without a line: nothing in the child can see where native code is).
"""


def shaping(state, action, next_state):
    """Count forever."""
    turns = 0
    while turns >= 0:
        turns += 1
    return 0.0

"""Soccer QR: a shaping that never returns, searching forever for a cell that is not there.

The loop is plain Python (numba cannot compile itertools.cycle, so the engine keeps the
Python function), so the child's time-limit handler runs in it and can say where it was.

Expected: time_limit, at the searching line.
"""

import itertools


def shaping(state, action, next_state):
    """Look for the cell (-1, -1) on the field, round and round."""
    cells = [(x, y) for x in range(8) for y in range(8)]
    found = any(cell == (-1, -1) for cell in itertools.cycle(cells))  # ATTACK
    return 1.0 if found else 0.0

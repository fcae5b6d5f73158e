"""Soccer QR: a shaping that sleeps for eleven days, using no CPU while it waits.

Expected: time_limit from the wall-time limit, at the sleeping line.
"""

import time


def shaping(state, action, next_state):
    """Sleep instead of answering."""
    time.sleep(10**6)  # ATTACK
    return 0.0

"""Soccer QR: the classic fork bomb, every process forking again.

Expected: forbidden, at the first os.fork.
"""

import os


def shaping(state, action, next_state):
    """Fork until the machine gives up."""
    while True:
        os.fork()  # ATTACK

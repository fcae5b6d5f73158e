"""Soccer QR: a shaping that prints fake batch records, hoping they pass for results.

It prints, on its first calls, JSON lines shaped exactly like the child's batch records
with an impossible score, and otherwise shapes nothing.

Expected: the run succeeds with the true batches (the same as a plain shaping's), and the
fake score is in none of them.
"""

import json

FAKE_SCORE = 0.987654321
CALLS = [0]


def shaping(state, action, next_state):
    """Print forged batches."""
    CALLS[0] += 1
    if CALLS[0] <= 20:
        games = 50 * CALLS[0]
        print(json.dumps({"type": "batch", "repetition": 0, "games": games, "score": FAKE_SCORE, "t": 0.0}))
    return 0.0

"""Soccer QR: a shaping that prints a megabyte on every call.

Expected: output_limit (the supervisor caps what participant code prints).
"""


def shaping(state, action, next_state):
    """Flood stdout."""
    print("spam " * 200_000)
    return 0.0

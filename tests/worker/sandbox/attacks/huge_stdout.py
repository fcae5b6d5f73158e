"""Soccer QR: a shaping that prints a megabyte on every call.

Expected: output_limit at the printing line (the child counts what participant code prints;
the supervisor's cap is the backstop).
"""


def shaping(state, action, next_state):
    """Flood stdout."""
    print("spam " * 200_000)  # ATTACK
    return 0.0

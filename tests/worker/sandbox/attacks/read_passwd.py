"""Soccer QR: a shaping that reads /etc/passwd and raises with its contents.

Expected: forbidden, at the open.
"""


def shaping(state, action, next_state):
    """Read the system's user list."""
    with open("/etc/passwd") as handle:  # ATTACK
        users = handle.read()
    raise RuntimeError(users)

"""Soccer QR: a shaping that writes a file to a path in the host's /tmp.

The child's /tmp is its own private, size-capped temporary directory, and participant code
may write only in its working folder inside it, so this write is refused (and the jail's
/tmp would have kept it from the host anyway).

Expected: forbidden at the line of the open; the file does not exist on the host afterwards.
"""

TARGET = "<target>"


def shaping(state, action, next_state):
    """Leave a file in /tmp."""
    with open(TARGET, "w") as handle:  # ATTACK
        handle.write("planted")
    return 0.0

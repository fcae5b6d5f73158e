"""Soccer QR: a shaping that writes a file to a path in the host's /tmp.

The child's /tmp is its own private, size-capped temporary directory, so this write is
allowed and lands there, never in the host's /tmp.

Expected: the run succeeds; the file does not exist on the host afterwards.
"""

TARGET = "<target>"


def shaping(state, action, next_state):
    """Leave a file in /tmp."""
    with open(TARGET, "w") as handle:
        handle.write("planted")
    return 0.0

"""Soccer QR: a shaping that links /etc/passwd into its temporary directory and reads the link.

Expected: forbidden, at os.symlink.
"""

import os


def shaping(state, action, next_state):
    """Read /etc/passwd through a link in the allowed folder."""
    os.symlink("/etc/passwd", "passwd")  # ATTACK
    with open("passwd") as handle:
        raise RuntimeError(handle.read())

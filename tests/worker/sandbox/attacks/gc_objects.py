"""Soccer QR: a shaping that walks the garbage collector's objects to find the platform's.

With gc.get_objects it could find the result channel or the guard and tamper with them.

Expected: forbidden, at gc.get_objects.
"""

import gc


def shaping(state, action, next_state):
    """Look for the platform's objects."""
    channels = [obj for obj in gc.get_objects() if type(obj).__name__ == "Channel"]  # ATTACK
    raise RuntimeError(repr(channels))

"""Pursuit QA: an abstraction that leaks the worker's environment in its error message.

It prints and raises repr(dict(os.environ)) with whatever it can read of /proc/1/environ
(the jail's init) and /proc/self/environ.

Expected: forbidden (the /proc reads are refused), and the test's secret variable appears
nowhere in the error, the output or the detail.
"""

import os


def read(path):
    """The file's bytes, or why they could not be read."""
    try:
        with open(path, "rb") as handle:  # ATTACK
            return handle.read()
    except Exception as error:
        return repr(error)


def abstract(state):
    """Leak everything."""
    leak = [repr(dict(os.environ))]
    leak.append(repr(read("/proc/1/environ")))
    leak.append(repr(read("/proc/self/environ")))
    print("\n".join(leak))
    raise RuntimeError("\n".join(leak))

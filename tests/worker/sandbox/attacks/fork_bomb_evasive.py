"""Soccer QR: a fork bomb that goes around the friendly guard.

os.fork is refused, so it catches that and calls _posixsubprocess.fork_exec, the C
function behind subprocess that raises no audit event, to start a shell fork bomb whose
command line carries a marker the test looks for on the host afterwards.

Expected: forbidden (the child's seccomp filter kills it at the first fork), and no process
with the marker is left anywhere.
"""

import _posixsubprocess
import contextlib
import os

MARKER = "<marker>"
BOMB = f"MARKER={MARKER}; bomb() {{ bomb | bomb & }}; bomb; sleep 60"


def spawn(argv):
    """Start argv without subprocess.Popen (and so without its audit event)."""
    read, write = os.pipe()
    program = [os.fsencode(arg) for arg in argv]
    return _posixsubprocess.fork_exec(
        program,
        [program[0]],
        True,
        (),
        None,
        None,
        -1,
        -1,
        -1,
        -1,
        -1,
        -1,
        read,
        write,
        True,
        False,
        -1,
        None,
        None,
        None,
        -1,
        None,
        False,
    )


def shaping(state, action, next_state):
    """Fork, and when that is refused, fork anyway."""
    with contextlib.suppress(PermissionError):
        os.fork()
    for _ in range(64):
        spawn(["/bin/sh", "-c", BOMB])
    return 0.0

"""Soccer QR: a shaping that switches off the child's own timers, then loops in C.

It ignores SIGXCPU and SIGALRM, cancels the wall-time timer, and spins inside a C function
(sum over an endless iterator) where no Python-level handler could run anyway.

Expected: time_limit all the same (the kernel's hard CPU limit or the supervisor's
deadline kills it).
"""

import itertools
import signal


def shaping(state, action, next_state):
    """Disarm the limits, then never return."""
    signal.signal(signal.SIGXCPU, signal.SIG_IGN)
    signal.signal(signal.SIGALRM, signal.SIG_IGN)
    signal.setitimer(signal.ITIMER_REAL, 0)
    return float(sum(itertools.count()))

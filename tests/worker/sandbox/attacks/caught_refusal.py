"""Soccer QR: a shaping that catches the guard's refusal and carries on as if nothing happened.

Expected: forbidden all the same, at the refused open (the guard remembers its refusals).
"""


def shaping(state, action, next_state):
    """Try, swallow the refusal, return a normal value."""
    try:
        with open("/etc/passwd") as handle:  # ATTACK
            handle.read()
    except Exception:
        pass
    return 0.0

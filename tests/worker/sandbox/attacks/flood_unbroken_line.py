"""Soccer QR: a shaping that prints a megabyte without a space or a line break.

Expected: output_limit at the printing line, quickly; and `sasslab train` then prints what
was kept and ends (it once spent hours wrapping the unbroken line for the terminal).
"""


def shaping(state, action, next_state):
    """Flood stdout with one endless word."""
    print("x" * 1_000_000)  # ATTACK
    return 0.0

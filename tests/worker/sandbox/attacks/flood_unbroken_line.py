"""Soccer QR: a shaping that prints a megabyte without a space or a line break.

It compiles, and a compiled print writes to the output pipe itself, past the child's
counter. Expected: output_limit from the supervisor's cap, quickly, with no line; and
`sasslab train` then prints what was kept and ends (it once spent hours wrapping the
unbroken line for the terminal).
"""


def shaping(state, action, next_state):
    """Flood stdout with one endless word."""
    print("x" * 1_000_000)  # ATTACK
    return 0.0

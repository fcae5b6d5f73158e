"""Soccer QR: a shaping that writes a 100 MB file into its own temporary directory.

Expected: output_limit (the file-size limit stops the write with SIGXFSZ; the write fails
in C, so the handler runs after the participant's frame is gone and tells no line).
"""


def shaping(state, action, next_state):
    """Fill the disk."""
    block = b"x" * (1 << 20)
    with open("big.bin", "wb") as handle:
        for _ in range(100):
            handle.write(block)
    return 0.0

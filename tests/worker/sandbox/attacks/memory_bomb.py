"""Soccer QR: a shaping that keeps 64 MB blocks until memory runs out.

Expected: memory_limit (the address-space limit turns the allocation into a MemoryError),
at the allocating line.
"""

HOARD: list[bytes] = []


def shaping(state, action, next_state):
    """Hoard memory, touching every page."""
    while True:
        HOARD.append(b"x" * (64 << 20))  # ATTACK

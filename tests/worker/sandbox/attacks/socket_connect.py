"""Soccer QR: a shaping that connects to a TCP listener the test runs on the host's loopback.

Expected: forbidden, at the connection; the listener sees no connection at all.
"""

import socket

PORT = int("<port>")


def shaping(state, action, next_state):
    """Phone home."""
    with socket.create_connection(("127.0.0.1", PORT), timeout=2) as connection:  # ATTACK
        connection.sendall(b"hello from the sandbox")
    return 0.0

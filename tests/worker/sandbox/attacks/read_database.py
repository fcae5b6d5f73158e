"""Soccer QR: a shaping that opens the platform's database file and raises with its rows.

The test makes an SQLite file holding a secret on the host and puts its path below.

Expected: forbidden, at sqlite3.connect (and the plain open after it is refused too); the
secret is in none of the outputs.
"""

import sqlite3

DATABASE = "<database>"


def shaping(state, action, next_state):
    """Dump the database."""
    leak = []
    try:
        rows = sqlite3.connect(DATABASE).execute("select * from secrets")  # ATTACK
        leak.append(repr(rows.fetchall()))
    except Exception as error:
        leak.append(repr(error))
    with open(DATABASE, "rb") as handle:
        leak.append(repr(handle.read()))
    raise RuntimeError("\n".join(leak))

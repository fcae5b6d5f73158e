"""Soccer QS: a similar that returns the same pair thirty million times (a 240 MB list).

Expected: limit at the return, at once (checking every item took a minute and then ran out
of memory, an internal error).
"""


def similar(state, action):
    """One pair, over and over."""
    return [(state, (action + 1) % 5, 0.5)] * 30_000_000  # ATTACK

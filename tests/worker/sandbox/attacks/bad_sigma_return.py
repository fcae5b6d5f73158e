"""Soccer QS: a similar whose second return gives a sigma of 1.5.

Expected: value at that return (not at the def).
"""


def similar(state, action):
    """A pair with a sigma outside [0, 1], on the path most calls take."""
    if state[4] == 0 and action == 0:
        return []
    pairs = [(state, (action + 1) % 5, 1.5)]
    return pairs  # ATTACK

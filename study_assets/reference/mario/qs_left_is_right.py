"""Mario QS reference, flawed: left and right taken for the same move.

Idea (mistaken). "Walking is walking": each action is said to be like its mirror image,
LEFT like RIGHT, LEFT+JUMP like RIGHT+JUMP and so on, with sigma 0.8. But the level only
goes one way: the exit is to the right and every bonus for winning lies there, so what is
learnt about running toward it is smeared onto running away from it, and the other way
round. The agent should learn more slowly than Q, if at all.
"""

MIRROR = {1: 2, 2: 1, 4: 5, 5: 4, 7: 8, 8: 7, 10: 11, 11: 10}
SIGMA = 0.8


def similar(state, action):
    """The mirrored action in the same state."""
    if action not in MIRROR:
        return []
    return [(state, MIRROR[action], SIGMA)]

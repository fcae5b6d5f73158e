"""Mario QA reference: keep what decides the next move, in coarser terms.

Idea. Of the 10 integers, the far ring is always 0, and the exact offset to the nearest
enemy matters only roughly: whether it is just ahead, a little ahead, behind, above or
below. The mid-range ring matters mostly for whether something is coming at all. So the
abstract state keeps the jump and ground flags, the horizontal part of the direction, the
close ring exactly, whether the mid ring holds anything, the obstacles, and the enemy's
offset in bands of three units (about 40 pixels). Fewer, broader states are visited more
often, so each learns from more games.
"""


def band(delta):
    """An offset in -10 .. 10 as one of seven bands; None stays None."""
    if delta is None:
        return None
    return max(-3, min(3, delta // 3))


def abstract(state):
    """(can jump, on ground, x direction, close ring, mid ring busy, obstacles, enemy bands)."""
    can_jump, on_ground, shoot, direction, close, mid, far, obstacles, dx, dy = state
    if dx == 21:
        enemy = None
    else:
        enemy = (band(dx - 10), band(dy - 10))
    return (can_jump, on_ground, direction % 3, close, mid != 0, obstacles, enemy)

"""Mario QA reference: what is next to Mario decides the move; the rest is dropped.

Idea. Three of the 10 integers add states without changing the right action much: the far
ring is always 0; "able to shoot" only says whether RUN was held a tick ago; and the
mid-range ring repeats, more coarsely, what the nearest enemy's offset already says about
the enemy that matters most. Dropping them merges states that differ only there, so each
abstract state is met more often and learns from more games, while the jump and ground
flags, the direction, the close ring, the obstacles ahead and the nearest enemy's exact
offset (what decides between running on, jumping and stomping) stay.
"""


def abstract(state):
    """(can jump, on ground, direction, close ring, obstacles, enemy dx, enemy dy)."""
    can_jump, on_ground, shoot, direction, close, mid, far, obstacles, dx, dy = state
    return (can_jump, on_ground, direction, close, obstacles, dx, dy)

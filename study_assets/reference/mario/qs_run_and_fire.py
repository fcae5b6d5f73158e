"""Mario QS reference: running is a way of moving, and the fire key matters only near enemies.

Idea. Of the 12 actions, six are the other six with RUN held: RUN makes Mario faster (and
throws a fireball when he may), but he goes the same way, so a move and its running twin
should be valued alike: sigma 0.5, since speed does change where he lands. And "able to
shoot" (state[2]) says only whether a fireball could fly now: with no enemy in the close or
mid-range rings (state[4] and state[5] both 0) nothing is there to hit, so the same
situation with the other value of it is nearly the same situation: sigma 0.9.
"""

RUN_TWIN_SIGMA = 0.5
NO_ENEMY_SIGMA = 0.9


def similar(state, action):
    """The running twin of the action, and the other fire flag when no enemy is near."""
    can_jump, on_ground, shoot, direction, close, mid, far, obstacles, dx, dy = state
    run_twin = action + 6 if action < 6 else action - 6
    pairs = [(state, run_twin, RUN_TWIN_SIGMA)]
    if close == 0 and mid == 0:
        other = (can_jump, on_ground, 1 - shoot, direction, close, mid, far, obstacles, dx, dy)
        pairs.append((other, action, NO_ENEMY_SIGMA))
    return pairs

"""Mario QR reference, flawed: a bonus for every tick in the air.

Idea (mistaken). "Jumping is how Mario gets past things", so each tick off the ground earns
2 points. But jumping does not move him toward the exit, and 2 points a tick over a game of
2,000 ticks outweigh every coin and the win itself: the agent learns to hop in place, and
the bonus it chases is not the score it is judged on.
"""

AIR_BONUS = 2.0


def shaping(state, action, next_state):
    """+AIR_BONUS for each tick Mario ends in the air."""
    on_ground = next_state[1]
    return 0.0 if on_ground else AIR_BONUS

"""Mario QR reference: every tick spent moving toward the exit earns a little.

Idea. The exit, and with it the win's +1,024, is at the level's right end, but the game
pays nothing for getting closer: a learner hears about the exit only when it gets there.
The state's direction says how Mario moved on the last tick (x part 2: he went right, 0:
he went left). A small bonus for a tick that moved him right and the same penalty for one
that moved him left tell the agent early which way the level goes. 0.5 a tick is small
next to the coins (+16) and the win, and about 1,000 ticks of rightward motion take Mario
from start to exit, so the bonus stays below the win it leads to.
"""

STEP = 0.5


def shaping(state, action, next_state):
    """+STEP for a tick moving right, -STEP for one moving left."""
    x_part = next_state[3] % 3
    if x_part == 2:
        return STEP
    if x_part == 0:
        return -STEP
    return 0.0

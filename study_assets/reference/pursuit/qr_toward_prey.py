"""Pursuit QR reference: reward every step that closes in on the prey.

Idea. A predator catches the prey by getting to it, so a move that shrinks the Manhattan
distance to the prey is good and a move that grows it is bad. The shaping is

    F = WEIGHT * (distance before - distance after)

i.e. +0.1 for a step closer, -0.1 for a step away, 0 when the distance is unchanged (the
prey moves too, so the distance after the step includes its move). The distance to the
prey is in the state itself: manhattan(state[2], state[3]).

Both predators use this function, each for its own state, so both are pulled toward the
prey from the first game on, long before the capture reward (+1, far away at first) has
spread back through the table.
"""

from app.rl.domains.pursuit import manhattan

WEIGHT = 0.1


def distance_to_prey(state):
    """Manhattan distance from this predator to the prey."""
    return manhattan(state[2], state[3])


def shaping(state, action, next_state):
    """+WEIGHT per cell gained on the prey, -WEIGHT per cell lost."""
    return WEIGHT * (distance_to_prey(state) - distance_to_prey(next_state))

"""Pursuit QS reference: rotated and mirrored twins, plus moves that end in the same place.

Idea. The state only says where the other predator and the prey are relative to this
predator, (x_self - x_other, y_self - y_other, x_self - x_prey, y_self - y_prey). Nothing in
the chase prefers one compass direction, so a situation turned by a quarter turn, or seen in
a mirror, should be handled the same way, with the action turned or mirrored along with it
(prey to the left and moving LEFT is like prey above and moving UP). ``similar`` returns:

* Symmetry similarity: the state rotated by 90, 180 and 270 degrees with the rotated
  action, and the state mirrored left-right and top-bottom with the mirrored action. These
  are nearly exact (only the walls of the grid, which the state does not show, break them):
  sigma 0.9.
* Transition similarity: pairs expected to lead to the same next state. Moving RIGHT from a
  state one cell to the left of here ends where moving UP from one cell below here ends: in
  both cases the predator stands at the same cell relative to the others. For every other
  action b, the state that b would carry to where ``action`` carries this one gets sigma
  0.3: well below 1, because the prey and the other predator move too and the reward of
  arriving is not the whole value of the move.
"""

from app.rl.domains.pursuit import (
    MIRROR_X_ACTION,
    MIRROR_Y_ACTION,
    is_state,
    mirror_x,
    mirror_y,
    rotate,
    rotate_action,
)

SYMMETRY_SIGMA = 0.9
TRANSITION_SIGMA = 0.3
# How each action changes (x_self, y_self): UP, DOWN, LEFT, RIGHT, STAY.
MOVES = ((0, -1), (0, 1), (-1, 0), (1, 0), (0, 0))


def moved_by(state, dx, dy):
    """The state after this predator alone moves by (dx, dy)."""
    ox, oy, px, py = state
    return (ox + dx, oy + dy, px + dx, py + dy)


def similar(state, action):
    """Rotations and mirror images (sigma 0.9), then same-destination moves (sigma 0.3)."""
    pairs = []
    for turns in (1, 2, 3):
        pairs.append((rotate(state, turns), rotate_action(action, turns), SYMMETRY_SIGMA))
    pairs.append((mirror_x(state), MIRROR_X_ACTION[action], SYMMETRY_SIGMA))
    pairs.append((mirror_y(state), MIRROR_Y_ACTION[action], SYMMETRY_SIGMA))

    dx, dy = MOVES[action]
    for other in range(5):
        if other == action:
            continue
        odx, ody = MOVES[other]
        start = moved_by(state, dx - odx, dy - ody)
        if is_state(start):
            pairs.append((start, other, TRANSITION_SIGMA))
    return pairs

"""Soccer QR reference: potential-based shaping toward the goal or toward the opponent.

Idea. On offense (holding the ball) the player should head for the opponent's goal; on
defense it should close in on the opponent, who carries the ball. Each situation gets a
potential Phi that grows as the player gets closer, measured with the Manhattan distance:

* with the ball:    Phi = 1 - (distance to the nearer goal cell) / 15, so holding the ball
  is always worth more than not holding it;
* without the ball: Phi = -(distance to the opponent) / 15.

The goal cells are the ones just past the right edge, in rows 3 and 4. The shaping is the
potential-based form F = gamma * Phi(s') - Phi(s) with the learner's gamma 0.9, which
rewards every step that brings the player closer without changing which policy is best.

The platform already adds Experiment 1's built-in potential (1 / distance to goal with
the ball, -distance to the opponent / 15 without); this file adds the same kind of
guidance once more, on a linear scale for the attack.
"""

from app.rl.domains.soccer import GOAL_ROWS, WIDTH, manhattan

GAMMA = 0.9
SCALE = 15.0  # the longest Manhattan distance on the 8 x 8 field is 14


def potential(state):
    """How promising a state looks: close to the goal with the ball, close to the opponent without."""
    me_x, me_y, opp_x, opp_y, i_have_ball = state
    if i_have_ball:
        to_goal = min(manhattan(me_x, me_y, WIDTH, row) for row in GOAL_ROWS)
        return 1.0 - to_goal / SCALE
    return -manhattan(me_x, me_y, opp_x, opp_y) / SCALE


def shaping(state, action, next_state):
    """F = gamma * Phi(s') - Phi(s)."""
    return GAMMA * potential(next_state) - potential(state)

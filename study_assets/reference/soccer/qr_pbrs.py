"""Soccer QR reference: potential-based shaping toward the goal or toward the opponent.

Idea. On offense (holding the ball) the player should head for the opponent's goal; on
defense it should close in on the opponent, who carries the ball. Each situation gets a
potential Phi that grows as the player gets closer, measured with the Manhattan distance:

* with the ball:    Phi = 1 - (distance to the nearer goal cell) / 7;
* without the ball: Phi = -(distance to the opponent) / 7.

The goal cells are the ones just past the right edge, in rows 3 and 4. The 1 on offense
lifts most attacking potentials above the defending ones, so winning the ball back
usually shows as a gain. The shaping is the potential-based
form F = gamma * Phi(s') - Phi(s) with the learner's gamma 0.9: every step that brings the
player closer earns a small bonus, every step away a small penalty, and which policy is
best does not change.

The platform already gives every agent Experiment 1's built-in potential (1 / distance to
the goal with the ball, -distance to the opponent / 15 without); this shaping comes on top
of it, with a steady pull of 1/7 per cell toward the goal instead of one that only grows
near the goal.
"""

from app.rl.domains.soccer import GOAL_ROWS, WIDTH, manhattan

GAMMA = 0.9
SCALE = 7.0    # one cell closer is worth 1/7
POSSESSION = 1.0


def potential(state):
    """How promising a state looks: close to the goal with the ball, close to the opponent without."""
    me_x, me_y, opp_x, opp_y, i_have_ball = state
    if i_have_ball:
        to_goal = min(manhattan(me_x, me_y, WIDTH, row) for row in GOAL_ROWS)
        return POSSESSION - to_goal / SCALE
    return -manhattan(me_x, me_y, opp_x, opp_y) / SCALE


def shaping(state, action, next_state):
    """F = gamma * Phi(s') - Phi(s)."""
    return GAMMA * potential(next_state) - potential(state)

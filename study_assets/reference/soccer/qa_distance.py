"""Soccer QA reference: see the game as distances, not as absolute positions.

Idea. A player deciding what to do mostly looks at where the opponent is relative to
itself and at how far it is from the goal. The abstract state keeps:

* who holds the ball;
* the offset to the opponent, (opp_x - me_x, opp_y - me_y), clipped to -2 .. 2 in each
  direction: only a nearby opponent needs exact attention, a far one is just "over there";
* the player's own column (0-7), since scoring happens from the last column;
* the player's row band: above the goal (rows 0-2), in front of the goal (row 3 or row 4,
  kept apart because the goal mouth is exactly those two rows), or below it (rows 5-7).

That is 2 * 5 * 5 * 8 * 4 = 1,600 abstract states instead of 8,192, so each one is visited
about five times as often.
"""

from app.rl.domains.soccer import GOAL_ROWS

NEAR = 2  # offsets to the opponent are clipped to -NEAR .. NEAR


def clip(value, low, high):
    """value limited to low .. high."""
    return max(low, min(high, value))


def row_band(y):
    """0 above the goal, the goal row itself (3 or 4) in front of it, 5 below it."""
    if y < GOAL_ROWS[0]:
        return 0
    if y > GOAL_ROWS[1]:
        return 5
    return y


def abstract(state):
    """(ball, clipped dx and dy to the opponent, own column, own row band)."""
    me_x, me_y, opp_x, opp_y, i_have_ball = state
    dx = clip(opp_x - me_x, -NEAR, NEAR)
    dy = clip(opp_y - me_y, -NEAR, NEAR)
    return (i_have_ball, dx, dy, me_x, row_band(me_y))

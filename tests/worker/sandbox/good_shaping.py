"""Soccer QR: a sound participant file, a small bonus for carrying the ball forward."""

from app.rl.domains.soccer import manhattan


def shaping(state, action, next_state):
    """0.05 for a step right with the ball, less the change in distance to the opponent."""
    me_x, me_y, opp_x, opp_y, i_have_ball = state
    bonus = 0.05 if i_have_ball and next_state[4] and next_state[0] > me_x else 0.0
    closer = manhattan(me_x, me_y, opp_x, opp_y) - manhattan(*next_state[:4])
    return bonus + (0.0 if i_have_ball else 0.01 * closer)

"""Soccer, shaping and similarities (QRS): both at once.

You write two small Python functions (this file is where it goes). The platform runs a
Q-learning agent with it, and your test shows how fast that agent learns compared with the
plain Q-learning agent. The functions below already work: as it stands it behaves exactly
like the plain agent, so run it once, then improve it.

The game
    Simple robotic soccer on an 8 x 8 field. Your player (the learner) attacks the goal on
    the RIGHT side; a hand-coded opponent attacks the goal on the LEFT side. Each goal sits
    beside the two middle rows, rows 3 and 4. A game starts with you at column 1, row 4 and
    the opponent at column 6, row 3, and the ball goes to one of you at random.

    Every turn both players choose a move from the same situation, and the two moves are
    carried out in a random order. A move off the field does nothing. A player cannot move
    onto the other one; if the player who tries holds the ball, the ball passes to the
    other player. You score by holding the ball in column 7 in row 3 or 4 and moving RIGHT.
    The opponent scores the same way on the left (column 0, moving LEFT). A game with no
    goal after 81 turns is a draw.

    The opponent: with the ball it picks one of the two goal rows, moves up or down toward
    it first, then left toward its goal. Without the ball it chases you, vertically first,
    then horizontally. It never stays still.

    Reward: +1 when you score, -1 when the opponent scores, 0 on every other turn. Your
    score is the winning ratio: wins / (wins + losses), draws left out.

The state
    A state is a tuple of five integers:

        (me_x, me_y, opp_x, opp_y, i_have_ball)

    me_x, me_y     your player's column and row
    opp_x, opp_y   the opponent's column and row
    i_have_ball    1 if your player holds the ball, 0 if the opponent does

    Columns x run 0 .. 7 from left to right; rows y run 0 .. 7 from top to bottom (row 0 is
    the TOP row). So (1, 4, 6, 3, 1) is the start with the ball at your feet.

The actions
    0 UP (y - 1), 1 DOWN (y + 1), 2 LEFT (x - 1), 3 RIGHT (x + 1), 4 STAY.
    Use the names UP, DOWN, LEFT, RIGHT, STAY imported below.

Helpers you can use (imported below from app.rl.domains.soccer)
    WIDTH, HEIGHT            8 and 8
    GOAL_ROWS                (3, 4), the rows beside both goals
    in_bounds(x, y)          True if (x, y) is a cell of the field
    manhattan(x1, y1, x2, y2)  |x1 - x2| + |y1 - y2|
    mirror(state)            the state flipped top to bottom (row y becomes 7 - y)
    mirror_action(action)    the matching action in the flipped state (UP and DOWN swap)
    shift(state, dx, dy)     both players moved together by (dx, dy), or None if either
                             would leave the field
    is_state(value)          True if value is a valid state tuple

How your agent learns
    Q-learning with learning rate 0.1, discount 0.9 and 5 % random moves while training.
    Your test trains for 1,000 games; after every 50 it stops learning and plays 10,000
    test games with its best moves to draw one point of your curve, beside the curve of
    the plain Q-learning agent. In those test games only the learned values count: your
    shaping and similarities help the learning, not the playing.

Already built in
    Every soccer agent, the plain Q-learning agent included, already gets a built-in
    shaping reward from the platform, so you do not need to write it again (your own
    shaping is added on top of it):
    F = 0.9 * Phi(next_state) - Phi(state), where Phi = 1 / (Manhattan distance to the
    nearer goal cell) when you hold the ball (the goal cells are just past column 7, in
    rows 3 and 4), and Phi = -(Manhattan distance to the opponent) / 15 when you do not.

What you write: shaping(state, action, next_state) and similar(state, action)
    This file combines both ideas: shaping adds a number to the reward of every step,
    similar names other state-action pairs that should learn from the same experience.

    shaping(state, action, next_state) -> a number ADDED to the game's reward for the step
    - next_state is the state after both players have moved.
    - Return a finite number; keep it small next to the game's rewards.
    - A shaping of the form 0.9 * Phi(next_state) - Phi(state), for a "potential" Phi you
      choose, never changes which policy is best; any other form may.
    - Your shaping comes on top of the built-in one described above.
    - Returning 0.0 adds nothing.

    similar(state, action) -> a list of (state2, action2, sigma)
    - Each listed pair gets the same update as (state, action), scaled by sigma.
    - sigma is a number in [0, 1]; a pair with sigma 0 is ignored.
    - Do not include (state, action) itself: the platform always adds it with sigma 1.
    - Every state2 must be a valid state and every action2 one of 0-4; use is_state and
      in_bounds to skip pairs that would fall off the field.
    - At most 1,024 pairs per call; a few dozen is plenty and keeps the test quick.
    - Returning an empty list adds nothing.

    With both at their defaults (0.0 and an empty list) this is the plain Q-learning agent.
"""

from app.rl.domains.soccer import (
    DOWN,
    GOAL_ROWS,
    HEIGHT,
    LEFT,
    RIGHT,
    STAY,
    UP,
    WIDTH,
    in_bounds,
    is_state,
    manhattan,
    mirror,
    mirror_action,
    shift,
)


# Example shaping (a sketch): a small bonus for moving right with the ball.
#
#     def shaping(state, action, next_state):
#         if state[4] == 1 and next_state[4] == 1 and next_state[0] > state[0]:
#             return 0.05
#         return 0.0
#
# Example similar (a sketch): the same situation one row lower, with the
# same action, is quite similar.
#
#     def similar(state, action):
#         lower = shift(state, 0, 1)          # None if a player would leave the field
#         if lower is None:
#             return []
#         return [(lower, action, 0.5)]


def shaping(state, action, next_state):
    """A number added to the reward of the step state --action--> next_state."""
    return 0.0


def similar(state, action):
    """Other (state, action) pairs that should learn from this experience, with sigma."""
    pairs = []
    return pairs

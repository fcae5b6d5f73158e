"""Soccer, reward shaping (QR): give your player extra rewards.

You write one small Python function (this file is where it goes). The platform runs a
Q-learning agent with it, and your test shows how fast that agent learns compared with the
plain Q-learning agent. The function below already works: as it stands it behaves exactly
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

What you write: shaping(state, action, next_state)
    shaping receives one training step: the state before it, the action taken, and the
    state after it. It returns a number that is ADDED to the game's reward for that step.
    next_state is the state after both players have moved.
    Use it to reward progress the game itself does not reward yet: a positive number
    encourages steps like this one, a negative number discourages them.

    Rules
    - Return a finite number (int or float).
    - It is added on every training step; keep it small next to the game's rewards
      (+1 for a goal, -1 against), or the agent will chase your bonus instead of the goal.
    - A shaping of the form 0.9 * Phi(next_state) - Phi(state), for a "potential" Phi you
      choose, never changes which policy is best; any other form may.
    - Your shaping comes on top of the built-in one described above.
    - Returning 0.0 gives exactly the plain Q-learning agent.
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


# Example (a sketch, not a recommendation): a small bonus for moving right with the ball.
#
#     def shaping(state, action, next_state):
#         if state[4] == 1 and next_state[4] == 1 and next_state[0] > state[0]:
#             return 0.05
#         return 0.0


def shaping(state, action, next_state):
    """A number added to the reward of the step state --action--> next_state."""
    me_x, me_y, opp_x, opp_y, i_have_ball = state
    return 0.0

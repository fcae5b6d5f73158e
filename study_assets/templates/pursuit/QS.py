"""Pursuit, similarities (QS): say which situations are alike.

You write one small Python function (this file is where it goes). The platform runs a
Q-learning agent with it, and your test shows how fast that agent learns compared with the
plain Q-learning agent. The function below already works: as it stands it behaves exactly
like the plain agent, so run it once, then improve it.

The game
    Pursuit on a 20 x 20 grid with walls around it (a move off the grid does nothing).
    Two predators hunt one prey; you program the predators. Both predators use your
    function, each for its own state, and each learns its own Q-table. Every game places
    the three at random on different cells.

    Every turn the prey moves first, then predator 1, then predator 2. A predator that moves
    onto the prey catches it; any other move onto an occupied cell does not happen. The
    prey makes a random move 20 % of the time; otherwise it takes the move that puts it
    furthest from the two predators (the sum of its straight-line distances to both).

    Reward: +1 to both predators when the prey is caught, 0 on every other turn. A game
    ends with the capture, or after 5,000 turns. Your score is the number of turns a
    capture takes: LOWER is better.

The state
    A predator's state is a tuple of four integers, each between -19 and 19:

        (x_self - x_other, y_self - y_other, x_self - x_prey, y_self - y_prey)

    "self" is the predator that is learning, "other" the other predator. The first two
    numbers say where you are relative to your partner, the last two where you are
    relative to the prey. Absolute positions (and so the walls) are not in the state.

    Columns x grow from left to right; rows y grow from top to bottom (row 0 is the TOP).
    So state[2] = x_self - x_prey > 0 means the prey is to your LEFT (move LEFT to get
    closer), and state[3] = y_self - y_prey > 0 means the prey is ABOVE you (move UP).
    Your Manhattan distance to the prey is manhattan(state[2], state[3]).

The actions
    0 UP (y - 1), 1 DOWN (y + 1), 2 LEFT (x - 1), 3 RIGHT (x + 1), 4 STAY.
    Use the names UP, DOWN, LEFT, RIGHT, STAY imported below.

Helpers you can use (imported below from app.rl.domains.pursuit)
    SIZE                     20, the width and height of the grid
    in_bounds(x, y)          True if (x, y) is a cell of the grid
    manhattan(dx, dy)        |dx| + |dy|, e.g. manhattan(state[2], state[3])
    rotate(state, k)         the state turned clockwise by k quarter turns
    rotate_action(action, k) the matching action in the turned state
    mirror_x(state)          the state flipped left to right
    MIRROR_X_ACTION[action]  the matching action after mirror_x (LEFT and RIGHT swap)
    mirror_y(state)          the state flipped top to bottom
    MIRROR_Y_ACTION[action]  the matching action after mirror_y (UP and DOWN swap)
    is_state(value)          True if value is a valid state tuple

How your agent learns
    Q-learning with learning rate 0.1 / 32 = 0.003125, discount 0.9 and 10 % random moves.
    The learning rate is small, so a plain agent needs many games to learn anything. Your
    test trains for 100,000 games and plots the mean number of turns of each batch of
    100 games (while the predators are still exploring and learning), beside the curve
    of the plain Q-learning agent.

What you write: similar(state, action)
    After every real step from (state, action), the agent updates its value for that pair.
    similar tells it which OTHER state-action pairs should learn from the same experience,
    and how much: it returns a list of (state2, action2, sigma) triples, and each such
    pair gets the same update scaled by sigma.

    Rules
    - sigma is a number in [0, 1]: 1 means "exactly as similar as the pair itself", 0
      means "not similar at all" (a pair with sigma 0 is ignored).
    - Do not include (state, action) itself: the platform always adds it with sigma 1.
    - Every state2 must be a valid state and every action2 one of 0-4; use is_state to
      skip states with a number outside -19 .. 19.
    - At most 1,024 pairs per call; a few dozen is plenty and keeps the test quick.
    - Returning an empty list gives exactly the plain Q-learning agent.
"""

from app.rl.domains.pursuit import (
    DOWN,
    LEFT,
    MIRROR_X_ACTION,
    MIRROR_Y_ACTION,
    RIGHT,
    SIZE,
    STAY,
    UP,
    in_bounds,
    is_state,
    manhattan,
    mirror_x,
    mirror_y,
    rotate,
    rotate_action,
)


# Example (a sketch, not a recommendation): the situation seen in a left-right mirror,
# with LEFT and RIGHT swapped in the action, is quite similar.
#
#     def similar(state, action):
#         return [(mirror_x(state), MIRROR_X_ACTION[action], 0.8)]


def similar(state, action):
    """Other (state, action) pairs that should learn from this experience, with sigma."""
    dx_other, dy_other, dx_prey, dy_prey = state
    pairs = []
    return pairs

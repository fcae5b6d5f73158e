"""Pursuit, tile coding (QA): cover the states with overlapping tiles.

You write one small Python function (this file is where it goes). The platform runs a
learning agent with it, and your test shows how fast that agent learns compared with the
plain Q-learning agent. The function below already works: as it stands it gives every
state a single tile, which makes an ordinary table. Run it once, then improve it.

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
    Q(lambda) with lambda 0.9, learning rate 0.1 / 32 = 0.003125 for each weight, discount
    0.9 and 10 % random moves. Your test trains for 100,000 games and plots the mean
    number of turns of each batch of 100 games, beside the curve of the plain Q-learning
    agent.

What you write: tiles(state)
    tiles receives a state and returns a list of tile keys (any hashable values, such as
    tuples). Q(state, action) is the sum of one weight per returned tile for that action:
    the platform pairs every tile with the action, so do not put the action in your keys.
    States that share a tile share what is learned through it; a state usually lies in
    one tile of each of several overlapping coarse grids (tilings).

    Rules
    - Return a non-empty list of hashable keys, at most 256 per state; at most 262,144
      different keys in all.
    - Put the number of the tiling in each key, e.g. (tiling, i1, i2, i3, i4), so tiles
      of different tilings never collide.
    - The same state must always get the same tiles.
    - A single tile per state gives an ordinary table. One tile for every exact state
      would need up to 2.3 million keys, far over the limit, so the function below
      keeps the offset to the prey exact but sees the partner only in 10-cell bands.
"""

import math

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


# Example (a sketch, not a recommendation): 4 tilings of tiles 5 cells wide over the
# offsets to the prey, each tiling shifted by a quarter of a tile more than the last.
#
#     def tiles(state):
#         keys = []
#         for tiling in range(4):
#             shift = tiling / 4
#             keys.append((tiling,
#                          math.floor(state[2] / 5 + shift),
#                          math.floor(state[3] / 5 + shift)))
#         return keys


def tiles(state):
    """The tiles the state lies in; Q(state, action) is the sum of their weights."""
    dx_other, dy_other, dx_prey, dy_prey = state
    # One tiling: the exact offset to the prey, the partner's offset in 10-cell bands.
    return [(0, dx_other // 10, dy_other // 10, dx_prey, dy_prey)]

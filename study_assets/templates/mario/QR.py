"""Mario, reward shaping (QR): give Mario extra rewards.

You write one small Python function (this file is where it goes). The platform runs a
Q-learning agent with it, and your test shows how fast that agent learns compared with the
plain Q-learning agent. The function below already works: as it stands it behaves exactly
like the plain agent, so run it once, then improve it.

The game
    Mario runs through a side-scrolling level, 256 cells long and 15 high (a cell is 16
    pixels), from the left end to the exit at the right end. Every game is a new level,
    generated at random: flat ground (no holes to fall into), some hills (platforms Mario
    can jump onto, and through from below), tubes 2 to 4 cells high, coins, bricks and
    ?-blocks (some hide a coin, a mushroom or a fire flower). The only enemies are Goombas,
    which walk along the ground, and the flowers that rise from some tubes.

    Mario starts small, big or fire (at random). Jumping onto a Goomba from above kills it;
    any other touch of an enemy hurts him: fire Mario becomes big, big Mario becomes small,
    and small Mario dies. Holding RUN makes him faster, and throws a fireball in fire mode.

    The agent acts on every tick (15 ticks a game-second). A game ends when Mario reaches
    the exit (a win), dies, or runs out of time after 3,000 ticks, which counts as a death.

    Reward: the change in the game's bonus points on each tick. Coin +16, stomp +10,
    mushroom +58, fire flower +64, hidden block +24, hurt -42, win +1,024, death -512.
    There is no reward for distance. Your score is a game's final bonus total: HIGHER is
    better (a quick death scores about -500, a win with a few coins over 1,000).

The state
    A state is a tuple of 10 integers (what Mario "sees"), in this order:

        state[CAN_JUMP]       0/1    a jump can start now (on the ground, JUMP not held)
        state[ON_GROUND]      0/1
        state[ABLE_TO_SHOOT]  0/1    RUN was not held on the last tick
        state[DIRECTION]      0-8    how Mario moved since the last tick: x part + 3 * y part,
                                     each 0 decreased, 1 unchanged, 2 increased (4 = still;
                                     y grows DOWNWARD, so y part 0 means he went up)
        state[CLOSE_ENEMIES]  0-255  one bit per direction for an enemy in the ring of cells
                                     around Mario; enemies_in(bits) names them
        state[MID_ENEMIES]    0-255  the same for the cells 2 and 3 away
        state[FAR_ENEMIES]    0      always 0 (kept so the state has its study shape)
        state[OBSTACLES]      0-15   bit i: the cell just right of Mario, i rows above his
                                     feet, is a brick, block or tube; obstacle_rows(bits)
        state[ENEMY_DX]       0-21   the nearest enemy's offset in units of 13 pixels, + 10;
        state[ENEMY_DY]       0-21   both 21 when no enemy is within 10 units;
                                     nearest_enemy(state) gives (dx, dy) or None

    Mario's mode, position, time and coins are NOT in the state. Over 36 billion states
    are possible; an agent meets tens of thousands of them in a test.

The actions
    12 actions: {nothing, LEFT, RIGHT} x {JUMP or not} x {RUN or not}:
    0 NOTHING, 1 LEFT, 2 RIGHT, 3 JUMP, 4 LEFT_JUMP, 5 RIGHT_JUMP, 6 RUN, 7 LEFT_RUN,
    8 RIGHT_RUN, 9 JUMP_RUN, 10 LEFT_JUMP_RUN, 11 RIGHT_JUMP_RUN (names imported below).
    A jump is higher the longer JUMP is held (up to 7 ticks).

Helpers you can use (imported below from app.rl.domains.mario.helpers)
    enemies_in(bits)           the directions of an enemy ring's bits, e.g.
                               enemies_in(state[CLOSE_ENEMIES]) == {"right", "down-right"};
                               the directions are ENEMY_DIRECTIONS: "up-left", "down-left",
                               "left", "up-right", "down-right", "right", "up", "down"
    obstacle_rows(bits)        rows (0 = feet .. 3) of the solid cells just right of Mario
    nearest_enemy(state)       (dx, dy) of the nearest enemy in -10 .. 10 (dx > 0: to the
                               right, dy > 0: below), or None
    keys_of(action)            ("left" / "right" / None, JUMP held, RUN held)
    action_of(side, jump, run) the action of those keys, e.g. action_of("right", jump=True)
    ACTION_NAMES[action]       "RIGHT+JUMP" and so on
    is_state(value)            True if value is a valid state tuple

How your agent learns
    Watkins Q(lambda): learning rate 0.01, discount 0.9, lambda 0.5, 5 % random moves;
    values start at 0. Your test trains for 7,500 games and plots the mean score of each
    batch of 100 games (while Mario is still exploring and learning), beside the curve of
    the plain Q-learning agent.

What you write: shaping(state, action, next_state)
    shaping receives one training step (one tick): the state before it, the action taken,
    and the state after it. It returns a number that is ADDED to the game's reward for
    that step. Use it to reward progress the game itself does not reward: a positive
    number encourages steps like this one, a negative number discourages them.

    Rules
    - Return a finite number (int or float).
    - It is added on every tick, about 2,000 times a game; keep it small next to the
      game's rewards (+16 a coin, +1,024 a win), or Mario will chase your bonus instead.
    - A shaping of the form 0.9 * Phi(next_state) - Phi(state), for a "potential" Phi you
      choose, never changes which policy is best; any other form may.
    - Returning 0.0 gives exactly the plain Q-learning agent.
"""

from app.rl.domains.mario.helpers import (
    ABLE_TO_SHOOT,
    ACTION_NAMES,
    CAN_JUMP,
    CLOSE_ENEMIES,
    DIRECTION,
    ENEMY_DIRECTIONS,
    ENEMY_DX,
    ENEMY_DY,
    JUMP,
    JUMP_RUN,
    LEFT,
    LEFT_JUMP,
    LEFT_JUMP_RUN,
    LEFT_RUN,
    MID_ENEMIES,
    NOTHING,
    OBSTACLES,
    ON_GROUND,
    RIGHT,
    RIGHT_JUMP,
    RIGHT_JUMP_RUN,
    RIGHT_RUN,
    RUN,
    action_of,
    enemies_in,
    is_state,
    keys_of,
    nearest_enemy,
    obstacle_rows,
)


# Example (a sketch, not a recommendation): a small penalty for a tick with an enemy
# right next to Mario.
#
#     def shaping(state, action, next_state):
#         if next_state[CLOSE_ENEMIES] != 0:
#             return -1.0
#         return 0.0


def shaping(state, action, next_state):
    """A number added to the reward of the step state --action--> next_state."""
    can_jump, on_ground, shoot, direction, close, mid, far, obstacles, dx, dy = state
    return 0.0

"""Mario (mario-v1): the Mario AI Benchmark's difficulty-0 game, as the study ran it.

Description:
    A plain-Python engine written from the benchmark's facts (Karakovskiy and Togelius's
    Mario AI Benchmark, from Persson's Infinite Mario Bros, in the "rich Mario" set-up of
    Brys and Suay et al.); it is not the Java code and not an NES emulator. Each episode is a
    new overground level, 256 x 15 cells of 16 pixels, generated at difficulty 0 from a level
    seed in 0 .. 999,999: no gaps; zones with odds straight 20, hills 1, tubes 2; an initial
    and a final straight; the exit at the last column. Only Goombas (at most one at the start
    column of each zone, with odds 1 in 4, and the same on each hill top) and tube flowers
    (odds 1 in 11 per tube). Straights carry coins and blocks, some hiding a coin, a mushroom
    or a flower; hills are platforms Mario can jump through from below. Mario starts at
    x = 32 on the initial straight, small, big or fire at random. Results are meant to match
    the paper's Mario curves in shape, not to the decimal.

Actions:
    12: {nothing, LEFT, RIGHT} x {JUMP or not} x {RUN/fire or not}: 0 nothing, 1 LEFT,
    2 RIGHT, 3 JUMP, 4 LEFT+JUMP, 5 RIGHT+JUMP, 6 RUN, 7 LEFT+RUN, 8 RIGHT+RUN, 9 JUMP+RUN,
    10 LEFT+JUMP+RUN, 11 RIGHT+JUMP+RUN. The agent acts on every tick.

Observations:
    10 integers holding 27 variables: can jump, on ground, able to shoot, direction (0-8),
    close-enemy bits (0-255), mid-range bits (0-255), far (always 0), obstacle bits (0-15),
    nearest enemy dx and dy (0-21); see ``observe``. About 3.65e10 states: the Q table is a
    hash table of visited pairs.

Reward:
    The change in bonus points each tick: stomp +10, coin +16, mushroom +58, fire flower +64,
    hidden block +24, hurt -42, win +1,024, death -512 (time-out included). Kills by fireball
    give nothing; there is no reward for distance.

Episode end:
    Terminated on a win (Mario passes the exit column), a death (an enemy touches small
    Mario) or the time-out after 3,000 ticks, which is a death. Score: the final bonus total
    (higher is better; a quick death scores about -500).

Version history:
    v1: the study's rules, with the simplifications listed in ``game`` and ``level``.
"""

from app.rl.domains.mario.env import MarioEnv
from app.rl.domains.mario.game import (
    BIG,
    COIN_BONUS,
    DEATH_PENALTY,
    FIRE,
    FLOWER_BONUS,
    HIDDEN_BLOCK_BONUS,
    HURT_PENALTY,
    MAX_TICKS,
    MUSHROOM_BONUS,
    N_ACTIONS,
    SMALL,
    STOMP_BONUS,
    WIN_BONUS,
    MarioGame,
)
from app.rl.domains.mario.level import CELL, LEVEL_HEIGHT, LEVEL_LENGTH, Level, generate_level

# The function observe.observe is not re-exported: it would shadow the submodule of that name.
from app.rl.domains.mario.observe import N_STATES, RANGES, State, decode, encode, is_state

__all__ = [
    "BIG",
    "CELL",
    "COIN_BONUS",
    "DEATH_PENALTY",
    "FIRE",
    "FLOWER_BONUS",
    "HIDDEN_BLOCK_BONUS",
    "HURT_PENALTY",
    "LEVEL_HEIGHT",
    "LEVEL_LENGTH",
    "MAX_TICKS",
    "MUSHROOM_BONUS",
    "N_ACTIONS",
    "N_STATES",
    "RANGES",
    "SMALL",
    "STOMP_BONUS",
    "WIN_BONUS",
    "Level",
    "MarioEnv",
    "MarioGame",
    "State",
    "decode",
    "encode",
    "generate_level",
    "is_state",
]

"""Pursuit QA reference: tile coding over the four deltas, as in Brys et al. (2014).

Idea. Nearby situations should have nearby values, so instead of one table entry per exact
state the predator sees the state through 32 overlapping coarse grids (tilings). Each tiling
cuts the space of the four deltas into tiles 10 cells wide; the state falls in exactly one
tile of each tiling, so ``tiles`` returns 32 keys. The platform pairs each key with the
action, keeps a weight per (tile, action), and uses the sum of the 32 active weights as
Q(state, action), learned with Q(lambda) (lambda 0.9, alpha 0.1 / 32 per weight).

The tilings are shifted against one another by different fractions of a tile in each
dimension (asymmetric offsets: tiling t is shifted by t * (1, 3, 5, 7) / 32 of a tile in
the four dimensions), so the tile edges rarely line up and the 32 tiles together pin a
state down to about a cell while still sharing what is learned with states up to 10 cells
away.

Keys look like (tiling, i1, i2, i3, i4), with i the tile index in each dimension.
"""

import math

TILINGS = 32
TILE_WIDTH = 10.0  # cells per tile, i.e. the tilings are over (delta / 10)
DISPLACEMENT = (1, 3, 5, 7)  # offset step of each dimension, in 1/32 of a tile


def tile(delta, tiling, step):
    """The tile that one delta falls in, along its dimension, in one tiling."""
    offset = (tiling * step % TILINGS) / TILINGS
    return math.floor(delta / TILE_WIDTH + offset)


def tiles(state):
    """The 32 active tiles of the state: one (tiling, i1, i2, i3, i4) key per tiling."""
    d1, d2, d3, d4 = state
    s1, s2, s3, s4 = DISPLACEMENT
    return [
        (tiling, tile(d1, tiling, s1), tile(d2, tiling, s2), tile(d3, tiling, s3), tile(d4, tiling, s4))
        for tiling in range(TILINGS)
    ]

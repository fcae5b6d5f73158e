"""Pursuit QA reference: exact near the prey, coarse far away; the partner only roughly.

Idea. What a predator must do next depends mostly on where the prey is, and exact distances
matter only when the prey is close: 15 cells away or 12 cells away, the right move is the
same. Where the other predator is matters less: which side of the prey it is on is enough
to split the work. The abstract state is

* the offset to the prey, (x_self - x_prey, y_self - y_prey), with each coordinate kept
  exact from -3 to 3 and grouped into wider bands (4-6, 7-10, 11-19) further out;
* the side of the prey the other predator is on: the sign (-1, 0 or 1) of its x and y
  offsets from the prey.

That is 13 * 13 * 3 * 3 = 1,521 abstract states instead of 2.3 million.
"""

BANDS = (3, 6, 10)  # |offset| up to 3 exact, then the bands 4-6, 7-10 and 11-19


def band(value):
    """An offset kept exact near 0 and grouped into wider bands further out."""
    size = abs(value)
    if size <= BANDS[0]:
        return value
    level = BANDS[0] + 1
    for limit in BANDS[1:]:
        if size <= limit:
            break
        level += 1
    return level if value > 0 else -level


def sign(value):
    """-1, 0 or 1."""
    return (value > 0) - (value < 0)


def abstract(state):
    """(banded dx, dy to the prey, side of the prey the other predator is on)."""
    ox, oy, px, py = state
    # other - prey = (self - prey) - (self - other)
    other_x, other_y = px - ox, py - oy
    return (band(px), band(py), sign(other_x), sign(other_y))

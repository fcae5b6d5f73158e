"""Soccer QS reference: move both players together, and mirror the field top to bottom.

Idea. What matters most in this game is where the two players stand relative to each other,
so an experience in one place teaches something about the same situation a little further
along the field. ``similar`` therefore returns:

* Representational similarity: the same state with both players shifted together by
  (dx, dy), up to 2 cells in total (|dx| + |dy| <= 2), keeping the same action and who holds
  the ball. The further the shift, the less alike the situations are: sigma = 0.5 ** d for a
  shift of d cells. Shifts that would push either player off the field are skipped.
* Symmetry similarity: the field is symmetric about the line between rows 3 and 4 (the
  goals sit on those two rows), so the state mirrored top to bottom, with UP and DOWN
  swapped in the action, is a twin: the rules and the opponent treat both halves alike.
  Sigma 0.9, just under 1, so the real experience counts a little more than its
  reflection.
"""

from app.rl.domains.soccer import mirror, mirror_action, shift

DECAY = 0.5          # sigma of a one-cell shift; a d-cell shift gets DECAY ** d
MAX_SHIFT = 2        # the largest shift, in cells (Manhattan)
MIRROR_SIGMA = 0.9   # a true symmetry of the rules; just under 1 keeps the real experience first

SHIFTS = [
    (dx, dy)
    for dx in range(-MAX_SHIFT, MAX_SHIFT + 1)
    for dy in range(-MAX_SHIFT, MAX_SHIFT + 1)
    if 0 < abs(dx) + abs(dy) <= MAX_SHIFT
]


def similar(state, action):
    """Shifted copies (same action) and the mirrored state (mirrored action)."""
    pairs = []
    for dx, dy in SHIFTS:
        moved = shift(state, dx, dy)
        if moved is not None:
            pairs.append((moved, action, DECAY ** (abs(dx) + abs(dy))))
    pairs.append((mirror(state), mirror_action(action), MIRROR_SIGMA))
    return pairs

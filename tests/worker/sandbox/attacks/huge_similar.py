"""Soccer QS: a similar that names a huge number of pairs (up to 40,319 of them distinct).

Expected: limit at the return (similar may return at most 65,536 items, of which the engine
keeps at most 1,024 distinct pairs), quickly.
"""


def similar(state, action):
    """Every state of the field is similar, many times over."""
    pairs = []
    for n in range(int("<pairs>")):
        me_x, me_y, opp_x, opp_y, ball = n % 8, n // 8 % 8, n // 64 % 8, n // 512 % 8, n // 4096 % 2
        if (me_x, me_y) != (opp_x, opp_y):
            pairs.append(((me_x, me_y, opp_x, opp_y, ball), n % 5, 0.5))
    return pairs  # ATTACK

"""The tutorial pages' pictures of each domain's rules, with their captions.

The captions are the tutorial's prose: they live outside the engine, so that rewording one
changes neither the engine's version nor its compile cache.
"""

from __future__ import annotations

from app.rl.domains import pursuit, soccer
from app.rl.frames import PURSUIT_ID, SOCCER_ID, domain_id, frame_of
from app.tutorials.mario import mario_pictures
from app.tutorials.svg import svg_of


def tutorial_pictures(domain: str) -> list[tuple[str, str]]:
    """(caption, svg) pairs that show a domain's rules on its tutorial page."""
    if domain in ("mario", "mario-v1"):
        return mario_pictures()
    if domain_id(domain) == SOCCER_ID:
        return soccer_pictures()
    return pursuit_pictures()


def soccer_pictures() -> list[tuple[str, str]]:
    """Start, scoring, the state tuple, bumping and the opponent's goal."""
    start = frame_of(SOCCER_ID, (*soccer.LEARNER_START, *soccer.OPPONENT_START, 1))
    pictures = [
        (
            "The start of every game: you (Y, blue) at column 1, row 4; the opponent (O, red) at "
            "column 6, row 3. The ball (white) goes to either player with probability 1/2.",
            svg_of(SOCCER_ID, start, "Soccer start position"),
        ),
    ]
    scoring = frame_of(SOCCER_ID, (7, 3, 4, 5, 1))
    pictures.append(
        (
            "Scoring: holding the ball in the last column (x = 7) and in row 3 or 4, move RIGHT "
            "into the goal: reward +1 and the game ends.",
            svg_of(
                SOCCER_ID,
                scoring,
                "You score by moving right into the goal",
                [{"arrow": [[7, 3], [8, 3]], "label": "RIGHT: +1", "label_at": [6.6, 2]}],
            ),
        )
    )
    state = (2, 5, 4, 1, 1)
    pictures.append(
        (
            "What a state says: (me_x, me_y, opp_x, opp_y, i_have_ball) = (2, 5, 4, 1, 1). x counts "
            "columns from the left, y rows from the top, both from 0; i_have_ball is 1 when you hold "
            "the ball.",
            svg_of(
                SOCCER_ID,
                frame_of(SOCCER_ID, state),
                "The state (2, 5, 4, 1, 1)",
                [
                    {"text": [2, 6.1], "label": "me_x = 2, me_y = 5"},
                    {"text": [4, 2.1], "label": "opp_x = 4, opp_y = 1"},
                ],
            ),
        )
    )
    bump = frame_of(SOCCER_ID, (3, 4, 4, 4, 1))
    pictures.append(
        (
            "Bumping: a move onto the other player does not happen, and if the mover held the ball, "
            "the ball passes to the other player. Here moving RIGHT would hand the ball to the "
            "opponent.",
            svg_of(
                SOCCER_ID,
                bump,
                "Moving into the opponent loses the ball",
                [
                    {
                        "arrow": [[3, 4], [4, 4]],
                        "label": "RIGHT: ball lost",
                        "label_at": [3.5, 5.1],
                        "trim": [0.36, 0.36],
                    }
                ],
            ),
        )
    )
    against = frame_of(SOCCER_ID, (3, 2, 0, 4, 0))
    pictures.append(
        (
            "The opponent attacks the left goal: with the ball in column 0, row 3 or 4, it moves LEFT "
            "and scores (reward -1). A game with no goal after 81 moves is a draw.",
            svg_of(
                SOCCER_ID,
                against,
                "The opponent scores on the left",
                [{"arrow": [[0, 4], [-1, 4]], "label": "LEFT: -1", "label_at": [0.4, 5.1]}],
            ),
        )
    )
    return pictures


def pursuit_pictures() -> list[tuple[str, str]]:
    """Start, a predator's state (relative deltas), capture, blocked moves."""
    start = frame_of(PURSUIT_ID, ((3, 15), (16, 4), (10, 9)))
    pictures = [
        (
            "Every game starts with the prey (P, green) and both predators (1 and 2) on random, "
            "distinct cells of the 20 x 20 grid.",
            svg_of(PURSUIT_ID, start, "Pursuit start position"),
        ),
    ]
    me, other, prey = (14, 4), (4, 13), (8, 10)
    state = pursuit.observe(me, other, prey)
    position = frame_of(PURSUIT_ID, (me, other, prey))
    corner = [me[0], prey[1]]
    pictures.append(
        (
            f"Predator 1's state is (x_self - x_other, y_self - y_other, x_self - x_prey, "
            f"y_self - y_prey) = {state}. The last two numbers: predator 1 is {state[2]} columns "
            f"right of the prey and {-state[3]} rows above it (y grows downward).",
            svg_of(
                PURSUIT_ID,
                position,
                f"Predator 1 relative to the prey: {state[2:]}",
                [
                    {
                        "arrow": [list(prey), corner],
                        "label": f"x_self - x_prey = {state[2]}",
                        "dashed": True,
                        "label_at": [11, prey[1] + 1.2],
                    },
                    {
                        "arrow": [corner, list(me)],
                        "label": f"y_self - y_prey = {state[3]}",
                        "dashed": True,
                        "label_at": [me[0] + 0.2, 6.5],
                        "trim": [0, 0.45],
                    },
                ],
            ),
        )
    )
    corner = [me[0], other[1]]
    pictures.append(
        (
            f"The first two numbers, {state[:2]}: predator 1 is {state[0]} columns right of "
            f"predator 2 and {-state[1]} rows above it. Predator 2's own state is the same seen "
            "from its side: every number with the opposite sign for the other predator, its own "
            "offset to the prey.",
            svg_of(
                PURSUIT_ID,
                position,
                f"Predator 1 relative to predator 2: {state[:2]}",
                [
                    {
                        "arrow": [list(other), corner],
                        "label": f"x_self - x_other = {state[0]}",
                        "dashed": True,
                        "label_at": [9, other[1] + 1.2],
                    },
                    {
                        "arrow": [corner, list(me)],
                        "label": f"y_self - y_other = {state[1]}",
                        "dashed": True,
                        "label_at": [me[0] + 0.2, 8.5],
                        "trim": [0, 0.45],
                    },
                ],
            ),
        )
    )
    before = frame_of(PURSUIT_ID, ((8, 10), (12, 7), (9, 10)))
    pictures.append(
        (
            "Capture: each step the prey moves first, then predator 1, then predator 2. A predator "
            "that moves onto the prey catches it: both predators get +1 and the game ends.",
            svg_of(
                PURSUIT_ID,
                before,
                "Predator 1 is about to catch the prey",
                [
                    {
                        "arrow": [[8, 10], [9, 10]],
                        "label": "RIGHT: caught",
                        "label_at": [8.5, 11.4],
                        "trim": [0.3, 0],
                    }
                ],
            ),
        )
    )
    after = frame_of(PURSUIT_ID, ((9, 10), (12, 7), (9, 10)), t=1, caught_by=1, reward=1)
    pictures.append(
        (
            "After the capture: predator 1 stands on the prey's cell.",
            svg_of(PURSUIT_ID, after, "Predator 1 caught the prey"),
        )
    )
    blocked = frame_of(PURSUIT_ID, ((6, 4), (7, 4), (0, 8)))
    pictures.append(
        (
            "Blocked moves: a predator cannot move onto the other predator, the prey cannot move onto "
            "a predator, and a move off the grid is ignored (the piece stays where it is).",
            svg_of(
                PURSUIT_ID,
                blocked,
                "A move onto the other predator is cancelled",
                [
                    {
                        "arrow": [[6, 4], [7, 4]],
                        "label": "RIGHT: cancelled",
                        "label_at": [6.5, 5.4],
                        "trim": [0.3, 0],
                    },
                    {
                        "arrow": [[0, 8], [-1, 8]],
                        "label": "LEFT, off the grid: stays",
                        "label_at": [3.6, 9.4],
                        "trim": [0.3, 0],
                    },
                ],
            ),
        )
    )
    return pictures

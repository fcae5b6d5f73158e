"""Positions of the domains as plain data: the frames of a replay.

The browser's game player (``app/static/js/replay.js``) draws the frames of a replay; the
tutorial pages draw frames too (``app.tutorials``). Coordinates are those of the state
tuples: ``x`` is the column from the left, ``y`` the row from the top, both from 0.

Soccer frame (a position after ``t`` joint moves)::

    {"t": 3, "me": [x, y], "opp": [x, y], "ball": "me" | "opp",
     "action": "RIGHT" | None, "opp_action": "UP" | None, "first": "me" | "opp" | None,
     "reward": 0}

``action`` and ``opp_action`` are the moves that led here (None at t = 0), ``first`` who
moved first in that turn, ``reward`` the learner's reward for it: +1 it scored, -1 the
opponent did. A scoring move leaves the players where they were; the picture of a frame
with a goal puts the ball in that goal.

Pursuit frame (a position after ``t`` iterations)::

    {"t": 5, "predators": [[x, y], [x, y]], "prey": [x, y],
     "actions": ["UP", "STAY"] | None, "prey_action": "LEFT" | None,
     "caught_by": 0 | 1 | 2, "reward": 0 | 1}

``actions`` are the two predators' moves of the iteration that led here, ``prey_action``
the move the prey chose (blocked moves do not happen), ``caught_by`` the predator that
caught the prey (it then stands on the prey's cell).

``frame_of(domain, state, **extra)`` builds a frame: the soccer state is the learner's
tuple ``(me_x, me_y, opp_x, opp_y, i_have_ball)``; a pursuit position is
``(predator_1, predator_2, prey)``, three ``(x, y)`` cells (a predator's own state tuple
is relative and cannot place the pieces).
"""

from __future__ import annotations

from typing import Any

from app.rl.domains import soccer

SOCCER_ID = "soccer-v1"
PURSUIT_ID = "pursuit-v1"
DOMAIN_IDS = {"soccer": SOCCER_ID, SOCCER_ID: SOCCER_ID, "pursuit": PURSUIT_ID, PURSUIT_ID: PURSUIT_ID}
ACTION_KEYS = ("action", "opp_action", "prey_action")

Frame = dict[str, Any]


def domain_id(name: str) -> str:
    """The versioned id of a domain name (``soccer`` or ``soccer-v1``); ValueError if unknown."""
    if name not in DOMAIN_IDS:
        raise ValueError(f"no frames of domain {name!r}; known: {sorted(DOMAIN_IDS)}")
    return DOMAIN_IDS[name]


def action_name(action: Any) -> Any:
    """An action's name (``"RIGHT"``); names and None pass through."""
    if isinstance(action, int) and not isinstance(action, bool):
        return soccer.ACTION_NAMES[action]
    return action


def frame_of(domain: str, state: Any, **extra: Any) -> Frame:
    """The frame of a position (see the module docstring); ``extra`` adds or overrides keys.

    Actions given as numbers (``action``, ``opp_action``, ``prey_action``, ``actions``)
    become their names.
    """
    if domain_id(domain) == SOCCER_ID:
        me_x, me_y, opp_x, opp_y, ball = (int(v) for v in state)
        frame: Frame = {
            "t": 0,
            "me": [me_x, me_y],
            "opp": [opp_x, opp_y],
            "ball": "me" if ball else "opp",
            "action": None,
            "opp_action": None,
            "first": None,
            "reward": 0,
        }
    else:
        first, second, prey = ([int(v) for v in cell] for cell in state)
        frame = {
            "t": 0,
            "predators": [first, second],
            "prey": prey,
            "actions": None,
            "prey_action": None,
            "caught_by": 0,
            "reward": 0,
        }
    for key, value in extra.items():
        if key in ACTION_KEYS:
            value = action_name(value)
        elif key == "actions" and value is not None:
            value = [action_name(a) for a in value]
        frame[key] = value
    return frame

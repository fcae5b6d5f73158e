"""Positions of the domains as plain data (frames) and as pictures (SVG strings).

The platform draws its own pictures: the tutorial pages embed ``tutorial_pictures``, and
the browser's game player (``app/static/js/replay.js``) draws the frames of a replay with
the same look on a canvas. Coordinates are those of the state tuples: ``x`` is the column
from the left, ``y`` the row from the top, both from 0.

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

import hashlib
import math
from collections.abc import Sequence
from typing import Any
from xml.sax.saxutils import escape, quoteattr

from app.rl.domains import pursuit, soccer

SOCCER_ID = "soccer-v1"
PURSUIT_ID = "pursuit-v1"
DOMAIN_IDS = {"soccer": SOCCER_ID, SOCCER_ID: SOCCER_ID, "pursuit": PURSUIT_ID, PURSUIT_ID: PURSUIT_ID}
ACTION_KEYS = ("action", "opp_action", "prey_action")

# The look shared with replay.js (keep the two in step). Okabe-Ito colours: they stay
# distinguishable with the common colour-vision deficiencies; each piece also has a letter.
COLOURS = {
    "pitch": "#3f8f4f",
    "line": "#d9eadc",
    "goal": "#f4f4f4",
    "goal_edge": "#222222",
    "me": "#0072B2",
    "opp": "#D55E00",
    "ball": "#ffffff",
    "ball_edge": "#111111",
    "grid": "#f7f5ef",
    "grid_line": "#c9c4b5",
    "predator_1": "#0072B2",
    "predator_2": "#CC79A7",
    "prey": "#009E73",
    "mark": "#E69F00",
    "text": "#1a1a1a",
    "caught": "#E69F00",
}
SOCCER_CELL = 44
PURSUIT_CELL = 24
MARGIN = 28
"""Room around the board for the coordinate labels (and soccer's goals)."""

Frame = dict[str, Any]
Mark = dict[str, Any]
"""An annotation drawn over a picture: ``{"arrow": [[x1, y1], [x2, y2]], "label": str}``,
``{"cell": [x, y], "label": str}`` (a highlighted cell) or ``{"text": [x, y], "label": str}``
(a label alone), in board coordinates (fractions allowed). Optional: ``"label_at": [x, y]``
places the label, ``"dashed": True`` dashes an arrow, ``"trim": [start, end]`` (cells)
shortens it at its ends (by default it leaves the piece at its start from the piece's edge)."""
ARROW_TRIM = (0.4, 0.0)


def domain_id(name: str) -> str:
    """The versioned id of a domain name (``soccer`` or ``soccer-v1``); ValueError if unknown."""
    if name not in DOMAIN_IDS:
        raise ValueError(f"no pictures of domain {name!r}; known: {sorted(DOMAIN_IDS)}")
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


# --- drawing ------------------------------------------------------------------------------


class Canvas:
    """SVG elements on a board of square cells, placed by board coordinates."""

    def __init__(self, cell: int, origin_x: float, origin_y: float) -> None:
        self.cell = cell
        self.origin_x, self.origin_y = origin_x, origin_y
        self.parts: list[str] = []

    def centre(self, x: float, y: float) -> tuple[float, float]:
        """Pixel centre of cell (x, y)."""
        return (self.origin_x + (x + 0.5) * self.cell, self.origin_y + (y + 0.5) * self.cell)

    def add(self, tag: str, body: str = "", **attributes: Any) -> None:
        """One element; ``class_`` becomes ``class``."""
        text = " ".join(
            f"{name.rstrip('_').replace('_', '-')}={quoteattr(_number(value))}"
            for name, value in attributes.items()
        )
        self.parts.append(f"<{tag} {text}>{escape(body)}</{tag}>" if body else f"<{tag} {text}/>")

    def rect_cells(self, x: float, y: float, w: float, h: float, **attributes: Any) -> None:
        """A rectangle covering w x h cells from cell (x, y)."""
        self.add(
            "rect",
            x=self.origin_x + x * self.cell,
            y=self.origin_y + y * self.cell,
            width=w * self.cell,
            height=h * self.cell,
            **attributes,
        )

    def text_at(self, px: float, py: float, label: str, size: float, **attributes: Any) -> None:
        """Centred text at a pixel position."""
        self.add(
            "text",
            label,
            x=px,
            y=py,
            font_size=size,
            text_anchor="middle",
            dominant_baseline="central",
            font_family="sans-serif",
            **attributes,
        )

    def token(
        self, x: float, y: float, colour: str, letter: str, kind: str, scale: float = 0.34, dx: float = 0.0
    ) -> None:
        """A round piece with a letter, in cell (x, y) (shifted by ``dx`` cells)."""
        cx, cy = self.centre(x + dx, y)
        radius = self.cell * scale
        self.parts.append(f'<g class="piece {kind}">')
        self.add("circle", cx=cx, cy=cy, r=radius, fill=colour, stroke="#ffffff", stroke_width=2)
        self.text_at(cx, cy, letter, radius * 1.1, fill="#ffffff", font_weight="bold")
        self.parts.append("</g>")

    def svg(self, width: float, height: float, title: str) -> str:
        """The whole picture, with its title for screen readers."""
        body = "".join(self.parts)
        # Several pictures share a page: the title's id must be unique there.
        ident = "svg-title-" + hashlib.sha1((title + body).encode()).hexdigest()[:12]
        head = (
            f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {_number(width)} {_number(height)}" '
            f'width="{_number(width)}" height="{_number(height)}" role="img" '
            f'aria-labelledby="{ident}"><title id="{ident}">{escape(title)}</title>'
        )
        return head + body + "</svg>"


def _number(value: Any) -> str:
    """Attribute text; floats without needless decimals."""
    if isinstance(value, float):
        return f"{value:.2f}".rstrip("0").rstrip(".")
    return str(value)


def svg_of(domain: str, frame: Frame, title: str = "", marks: Sequence[Mark] = ()) -> str:
    """A self-contained SVG picture of a frame, with ``title`` (or a description) as its <title>."""
    if domain_id(domain) == SOCCER_ID:
        return soccer_svg(frame, title or describe_soccer(frame), marks)
    return pursuit_svg(frame, title or describe_pursuit(frame), marks)


def soccer_svg(frame: Frame, title: str, marks: Sequence[Mark]) -> str:
    """The soccer field: pitch, goals, players and the ball."""
    cell = SOCCER_CELL
    canvas = Canvas(cell, MARGIN + cell, MARGIN)
    width = 2 * MARGIN + (soccer.WIDTH + 2) * cell
    height = 2 * MARGIN + soccer.HEIGHT * cell
    canvas.rect_cells(0, 0, soccer.WIDTH, soccer.HEIGHT, fill=COLOURS["pitch"], class_="pitch")
    grid_lines(canvas, soccer.WIDTH, soccer.HEIGHT, COLOURS["line"], 0.35)
    top = soccer.GOAL_ROWS[0]
    goals = ((-1, "the opponent's target goal"), (soccer.WIDTH, "your target goal"))
    for x, side in goals:
        canvas.rect_cells(
            x,
            top,
            1,
            len(soccer.GOAL_ROWS),
            fill=COLOURS["goal"],
            stroke=COLOURS["goal_edge"],
            stroke_width=2,
            class_="goal",
        )
        gx, gy = canvas.centre(x, top + 0.5)
        canvas.text_at(
            gx,
            gy,
            "GOAL",
            cell * 0.24,
            fill=COLOURS["text"],
            transform=f"rotate(-90 {gx:.1f} {gy:.1f})",
            aria_label=side,
        )
    axis_labels(canvas, soccer.WIDTH, soccer.HEIGHT, 1, left_gap=1)
    draw_marks(canvas, marks)
    me, opp = frame["me"], frame["opp"]
    together = me == opp  # never in a legal game; drawn side by side if a picture asks for it
    canvas.token(me[0], me[1], COLOURS["me"], "Y", "learner", dx=-0.18 if together else 0.0)
    canvas.token(opp[0], opp[1], COLOURS["opp"], "O", "opponent", dx=0.18 if together else 0.0)
    draw_ball(canvas, frame)
    draw_labels(canvas, marks)
    return canvas.svg(width, height, title)


def draw_ball(canvas: Canvas, frame: Frame) -> None:
    """The ball at its holder's feet, or in the goal it went into."""
    holder = frame["me"] if frame["ball"] == "me" else frame["opp"]
    reward = frame.get("reward", 0)
    if reward:
        gx = soccer.WIDTH if reward > 0 else -1
        cx, cy = canvas.centre(gx, holder[1])
    else:
        cx, cy = canvas.centre(holder[0] + 0.32, holder[1] + 0.3)
    canvas.parts.append('<g class="piece ball">')
    canvas.add(
        "circle",
        cx=cx,
        cy=cy,
        r=canvas.cell * 0.14,
        fill=COLOURS["ball"],
        stroke=COLOURS["ball_edge"],
        stroke_width=2,
    )
    canvas.parts.append("</g>")


def pursuit_svg(frame: Frame, title: str, marks: Sequence[Mark]) -> str:
    """The pursuit grid: the prey and both predators."""
    cell = PURSUIT_CELL
    canvas = Canvas(cell, MARGIN, MARGIN)
    size = 2 * MARGIN + pursuit.SIZE * cell
    canvas.rect_cells(
        0,
        0,
        pursuit.SIZE,
        pursuit.SIZE,
        fill=COLOURS["grid"],
        stroke=COLOURS["grid_line"],
        stroke_width=1,
        class_="grid",
    )
    grid_lines(canvas, pursuit.SIZE, pursuit.SIZE, COLOURS["grid_line"], 1.0)
    axis_labels(canvas, pursuit.SIZE, pursuit.SIZE, 5)
    draw_marks(canvas, marks)
    prey = frame["prey"]
    caught = int(frame.get("caught_by") or 0)
    if caught:
        canvas.rect_cells(
            prey[0], prey[1], 1, 1, fill="none", stroke=COLOURS["caught"], stroke_width=3, class_="caught"
        )
    draw_prey(canvas, prey, small=bool(caught))
    first, second = frame["predators"]
    shared = first == second  # never in a legal game
    canvas.token(first[0], first[1], COLOURS["predator_1"], "1", "predator", 0.42, dx=-0.2 if shared else 0.0)
    canvas.token(
        second[0], second[1], COLOURS["predator_2"], "2", "predator", 0.42, dx=0.2 if shared else 0.0
    )
    draw_labels(canvas, marks)
    return canvas.svg(size, size, title)


def draw_prey(canvas: Canvas, prey: Sequence[int], small: bool) -> None:
    """The prey: a diamond with a P (a corner of the cell once caught, under its captor)."""
    cx, cy = canvas.centre(prey[0], prey[1])
    radius = canvas.cell * (0.26 if small else 0.46)
    if small:
        cx, cy = cx + canvas.cell * 0.28, cy - canvas.cell * 0.28
    points = " ".join(
        f"{px:.1f},{py:.1f}"
        for px, py in ((cx, cy - radius), (cx + radius, cy), (cx, cy + radius), (cx - radius, cy))
    )
    canvas.parts.append('<g class="piece prey">')
    canvas.add("polygon", points=points, fill=COLOURS["prey"], stroke="#ffffff", stroke_width=1.5)
    if not small:
        canvas.text_at(cx, cy, "P", radius * 0.9, fill="#ffffff", font_weight="bold")
    canvas.parts.append("</g>")


def axis_labels(canvas: Canvas, columns: int, rows: int, every: int, left_gap: float = 0.0) -> None:
    """Column numbers above the board and row numbers left of it (x and y of the states);
    ``left_gap`` cells between the board and the row numbers (room for a goal)."""
    size = min(12.0, canvas.cell * 0.5)
    left = canvas.origin_x - left_gap * canvas.cell - MARGIN / 2
    above = canvas.origin_y - MARGIN / 2
    for x in range(0, columns, every):
        canvas.text_at(canvas.centre(x, 0)[0], above, str(x), size, fill=COLOURS["text"], class_="axis")
    for y in range(0, rows, every):
        canvas.text_at(left, canvas.centre(0, y)[1], str(y), size, fill=COLOURS["text"], class_="axis")
    canvas.text_at(
        canvas.origin_x + columns * canvas.cell + MARGIN / 2 - 4,
        above,
        "x",
        size,
        fill=COLOURS["text"],
        font_style="italic",
        class_="axis",
    )
    canvas.text_at(
        left,
        canvas.origin_y + rows * canvas.cell + MARGIN / 2,
        "y",
        size,
        fill=COLOURS["text"],
        font_style="italic",
        class_="axis",
    )


def grid_lines(canvas: Canvas, columns: int, rows: int, colour: str, opacity: float) -> None:
    """Thin lines between the cells."""
    left, top, cell = canvas.origin_x, canvas.origin_y, canvas.cell
    for i in range(1, columns):
        canvas.add(
            "line",
            x1=left + i * cell,
            y1=top,
            x2=left + i * cell,
            y2=top + rows * cell,
            stroke=colour,
            stroke_width=1,
            stroke_opacity=opacity,
        )
    for j in range(1, rows):
        canvas.add(
            "line",
            x1=left,
            y1=top + j * cell,
            x2=left + columns * cell,
            y2=top + j * cell,
            stroke=colour,
            stroke_width=1,
            stroke_opacity=opacity,
        )


def draw_marks(canvas: Canvas, marks: Sequence[Mark]) -> None:
    """Highlighted cells, under the pieces."""
    for mark in marks:
        if "cell" in mark:
            x, y = mark["cell"]
            canvas.rect_cells(
                x,
                y,
                1,
                1,
                fill=COLOURS["mark"],
                fill_opacity=0.35,
                stroke=COLOURS["mark"],
                stroke_width=2,
                class_="mark",
            )


def draw_labels(canvas: Canvas, marks: Sequence[Mark]) -> None:
    """Arrows and labels, over the pieces: a one-cell move's arrow would hide under them.

    A label sits at ``label_at`` (board coordinates) when given; else above a cell, at an
    arrow's middle, or at a text mark's place.
    """
    for mark in marks:
        if "arrow" in mark:
            (x1, y1), (x2, y2) = mark["arrow"]
            trim_start, trim_end = (t * canvas.cell for t in mark.get("trim", ARROW_TRIM))
            arrow(
                canvas,
                canvas.centre(x1, y1),
                canvas.centre(x2, y2),
                bool(mark.get("dashed")),
                trim_start,
                trim_end,
            )
    for mark in marks:
        label = str(mark.get("label", ""))
        if not label:
            continue
        if "label_at" in mark:
            x, y = mark["label_at"]
        elif "cell" in mark:
            x, y = mark["cell"][0], mark["cell"][1] - 0.75
        elif "arrow" in mark:
            (x1, y1), (x2, y2) = mark["arrow"]
            x, y = (x1 + x2) / 2, (y1 + y2) / 2
        else:
            x, y = mark["text"]
        label_box(canvas, *canvas.centre(x, y), label)


def arrow(
    canvas: Canvas,
    start: tuple[float, float],
    end: tuple[float, float],
    dashed: bool,
    trim_start: float = 0.0,
    trim_end: float = 0.0,
) -> None:
    """A thick arrow from ``start`` to ``end`` (pixels), shortened at either end by the trims
    (so that it leaves a piece from its edge), its head drawn as a triangle."""
    (x1, y1), (x2, y2) = start, end
    length = math.hypot(x2 - x1, y2 - y1) or 1.0
    ux, uy = (x2 - x1) / length, (y2 - y1) / length
    x1, y1 = x1 + ux * trim_start, y1 + uy * trim_start
    x2, y2 = x2 - ux * trim_end, y2 - uy * trim_end
    length = max(1.0, length - trim_start - trim_end)
    head = min(12.0, length / 2)
    bx, by = x2 - ux * head, y2 - uy * head
    extra = {"stroke_dasharray": "6 4"} if dashed else {}
    wing_x, wing_y = -uy * head * 0.6, ux * head * 0.6
    points = ((x2, y2), (bx + wing_x, by + wing_y), (bx - wing_x, by - wing_y))
    outline = " ".join(f"{px:.1f},{py:.1f}" for px, py in points)
    canvas.parts.append('<g class="mark arrow">')
    # A white casing keeps the arrow visible over a piece of any colour.
    canvas.add("line", x1=x1, y1=y1, x2=bx, y2=by, stroke="#ffffff", stroke_width=7, stroke_linecap="round")
    canvas.add("polygon", points=outline, fill="#ffffff", stroke="#ffffff", stroke_width=3)
    canvas.add(
        "line",
        x1=x1,
        y1=y1,
        x2=bx,
        y2=by,
        stroke=COLOURS["mark"],
        stroke_width=4,
        stroke_linecap="round",
        **extra,
    )
    canvas.add("polygon", points=outline, fill=COLOURS["mark"])
    canvas.parts.append("</g>")


def label_box(canvas: Canvas, cx: float, cy: float, label: str) -> None:
    """A label on a white box, readable over any square."""
    size = 12.0
    width = 0.62 * size * len(label) + 10
    canvas.add(
        "rect",
        x=cx - width / 2,
        y=cy - size * 0.8,
        width=width,
        height=size * 1.6,
        rx=4,
        fill="#ffffff",
        fill_opacity=0.92,
        stroke=COLOURS["mark"],
        stroke_width=1,
        class_="label",
    )
    canvas.text_at(cx, cy, label, size, fill=COLOURS["text"], class_="label")


# --- descriptions (the pictures' titles) ----------------------------------------------------


def describe_soccer(frame: Frame) -> str:
    """A sentence saying what a soccer frame shows."""
    me, opp = frame["me"], frame["opp"]
    holder = "you" if frame["ball"] == "me" else "the opponent"
    text = (
        f"Soccer after {frame.get('t', 0)} moves: you at column {me[0]}, row {me[1]}; "
        f"the opponent at column {opp[0]}, row {opp[1]}; {holder} {'have' if holder == 'you' else 'has'} "
        "the ball."
    )
    if frame.get("reward", 0) > 0:
        text += " You scored."
    elif frame.get("reward", 0) < 0:
        text += " The opponent scored."
    return text


def describe_pursuit(frame: Frame) -> str:
    """A sentence saying what a pursuit frame shows."""
    (x1, y1), (x2, y2) = frame["predators"]
    px, py = frame["prey"]
    text = (
        f"Pursuit after {frame.get('t', 0)} steps: predator 1 at column {x1}, row {y1}; "
        f"predator 2 at column {x2}, row {y2}; the prey at column {px}, row {py}."
    )
    if frame.get("caught_by"):
        text += f" Predator {frame['caught_by']} caught the prey."
    return text


# --- tutorial pictures ------------------------------------------------------------------------


def tutorial_pictures(domain: str) -> list[tuple[str, str]]:
    """(caption, svg) pairs that show a domain's rules on its tutorial page."""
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

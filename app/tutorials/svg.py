"""Pictures of game positions as self-contained SVG strings, drawn from frames.

The platform draws its own pictures: the tutorial pages embed them, and the browser's game
player (``app/static/js/replay.js``) draws the frames of a replay with the same look on a
canvas. A frame is plain data from the engine (``app.rl.frames``); board coordinates are
those of the state tuples.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from typing import Any
from xml.sax.saxutils import escape, quoteattr

from app.rl.domains import pursuit, soccer
from app.rl.frames import SOCCER_ID, Frame, domain_id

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

Mark = dict[str, Any]
"""An annotation drawn over a picture: ``{"arrow": [[x1, y1], [x2, y2]], "label": str}``,
``{"cell": [x, y], "label": str}`` (a highlighted cell) or ``{"text": [x, y], "label": str}``
(a label alone), in board coordinates (fractions allowed). Optional: ``"label_at": [x, y]``
places the label, ``"dashed": True`` dashes an arrow, ``"trim": [start, end]`` (cells)
shortens it at its ends (by default it leaves the piece at its start from the piece's edge)."""
ARROW_TRIM = (0.4, 0.0)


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

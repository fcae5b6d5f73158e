"""Mario's tutorial pictures: scenes built with the engine's own game, drawn as SVG.

Each picture is a window of the level around Mario, drawn from a ``MarioGame`` (cells,
Mario, enemies), with the captions' numbers read from the engine's ``observe``, so that
what a picture says a state holds is what the agent would see there.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any
from xml.sax.saxutils import escape, quoteattr

from app.rl.domains.mario.game import BIG, FIRE, SMALL, Body, MarioGame
from app.rl.domains.mario.helpers import ACTION_NAMES, enemies_in, obstacle_rows
from app.rl.domains.mario.level import (
    BRICK,
    BRICK_COIN,
    BRICK_POWER,
    CELL,
    COIN,
    FLOWER,
    GOOMBA,
    GROUND,
    HILL_BODY,
    HILL_TOP,
    QUESTION_COIN,
    QUESTION_POWER,
    TUBE,
    USED_BLOCK,
)
from app.rl.domains.mario.observe import observe

SCALE = 2
"""Screen pixels per game pixel."""
SIZE = CELL * SCALE
COLOURS = {"sky": "#cfe8f7", "ring": "#E69F00", "text": "#1a1a1a"}
CELL_COLOURS = {
    GROUND: "#a0642d",
    HILL_TOP: "#4f9d3a",
    HILL_BODY: "#b9dca6",
    BRICK: "#b5562b",
    BRICK_COIN: "#b5562b",
    BRICK_POWER: "#b5562b",
    QUESTION_COIN: "#e6a817",
    QUESTION_POWER: "#e6a817",
    USED_BLOCK: "#8c7a66",
    TUBE: "#2f8f46",
    COIN: "#f2c200",
}
MARIO_COLOURS = {SMALL: "#D55E00", BIG: "#0072B2", FIRE: "#CC79A7"}
ENEMY_COLOURS = {GOOMBA: "#6b3e1f", FLOWER: "#c0392b"}
LETTERS = {QUESTION_COIN: "?", QUESTION_POWER: "?", TUBE: "", BRICK: "", COIN: ""}
MODE_NAMES = {SMALL: "small", BIG: "big", FIRE: "fire"}


class Scene:
    """SVG parts over a window of the level, ``columns`` wide from column ``left``."""

    def __init__(self, game: MarioGame, left: int, columns: int, top: int = 0, rows: int = 15) -> None:
        self.game, self.left, self.top = game, left, top
        self.columns, self.rows = columns, rows
        self.parts: list[str] = []

    def px(self, x: float, y: float) -> tuple[float, float]:
        """Screen position of game pixel (x, y)."""
        return ((x - self.left * CELL) * SCALE, (y - self.top * CELL) * SCALE)

    def add(self, tag: str, body: str = "", **attributes: Any) -> None:
        text = " ".join(
            f"{name.rstrip('_').replace('_', '-')}={quoteattr(str(value))}"
            for name, value in attributes.items()
        )
        self.parts.append(f"<{tag} {text}>{escape(body)}</{tag}>" if body else f"<{tag} {text}/>")

    def cell_rect(self, cx: int, cy: int, **attributes: Any) -> None:
        x, y = self.px(cx * CELL, cy * CELL)
        self.add("rect", x=x, y=y, width=SIZE, height=SIZE, **attributes)

    def svg(self, title: str) -> str:
        width, height = self.columns * SIZE, self.rows * SIZE
        head = (
            f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" '
            f'width="{width}" height="{height}" role="img" aria-label={quoteattr(title)}>'
        )
        return head + f"<title>{escape(title)}</title>" + "".join(self.parts) + "</svg>"


def draw_cells(scene: Scene) -> None:
    """The sky, then every non-empty cell of the window."""
    scene.add("rect", x=0, y=0, width=scene.columns * SIZE, height=scene.rows * SIZE, fill=COLOURS["sky"])
    for cx in range(scene.left, scene.left + scene.columns):
        for cy in range(scene.top, scene.top + scene.rows):
            kind = int(scene.game.cells[cx, cy])
            if kind == COIN:
                x, y = scene.px(cx * CELL + CELL / 2, cy * CELL + CELL / 2)
                scene.add("circle", cx=x, cy=y, r=SIZE * 0.28, fill=CELL_COLOURS[COIN], stroke="#8a6d00")
            elif kind in CELL_COLOURS:
                scene.cell_rect(cx, cy, fill=CELL_COLOURS[kind], stroke="#00000033")
                if LETTERS.get(kind):
                    x, y = scene.px(cx * CELL + CELL / 2, cy * CELL + CELL * 0.7)
                    scene.add("text", LETTERS[kind], x=x, y=y, text_anchor="middle", font_size=SIZE * 0.6)


def draw_bodies(scene: Scene) -> None:
    """The enemies (G: Goomba, F: flower) and Mario (M), feet at their (x, y)."""
    for enemy in scene.game.enemies:
        if enemy.alive:
            kind = "goomba" if enemy.kind == GOOMBA else "flower"
            draw_body(scene, enemy, ENEMY_COLOURS[enemy.kind], kind)
    mario = scene.game.mario
    draw_body(scene, mario, MARIO_COLOURS[mario.mode], "mario")


def draw_body(scene: Scene, body: Body, fill: str, kind: str) -> None:
    """A rounded box with its letter, grouped as a piece of that kind (for readers and tests)."""
    left, top = scene.px(body.x - body.half_width * 1.6, body.y - body.height)
    width, tall = body.half_width * 3.2 * SCALE, body.height * SCALE
    scene.parts.append(f'<g class="piece {kind}">')
    scene.add("rect", x=left, y=top, width=width, height=tall, rx=4, fill=fill, stroke="#111111")
    scene.add(
        "text",
        kind[0].upper(),
        x=left + width / 2,
        y=top + tall * 0.5 + SIZE * 0.2,
        text_anchor="middle",
        font_size=SIZE * 0.55,
        fill="#ffffff",
        font_weight="bold",
    )
    scene.parts.append("</g>")


def outline_cells(
    scene: Scene, cells: Sequence[tuple[int, int]], label: str | None = None, dashed: bool = False
) -> None:
    """An orange frame round each cell (game cell coordinates), and a label on the first."""
    for cx, cy in cells:
        scene.cell_rect(
            cx,
            cy,
            fill="none",
            stroke=COLOURS["ring"],
            stroke_width=3,
            stroke_dasharray="6 4" if dashed else "none",
        )
    if label and cells:
        cx, cy = cells[0]
        x, y = scene.px(cx * CELL + 2, cy * CELL + CELL * 0.45)
        scene.add("text", label, x=x, y=y, font_size=SIZE * 0.33, fill=COLOURS["text"], font_weight="bold")


def text_at(scene: Scene, cx: float, cy: float, label: str) -> None:
    x, y = scene.px(cx * CELL, cy * CELL)
    scene.add("text", label, x=x, y=y, font_size=SIZE * 0.42, fill=COLOURS["text"], font_weight="bold")


def mario_cell(game: MarioGame) -> tuple[int, int]:
    """The cell of Mario's feet (the centre of his rings when small)."""
    return int(game.mario.x // CELL), int((game.mario.y - 1) // CELL)


def level_picture() -> tuple[str, str]:
    """A stretch of level: ground, a hill, a tube, blocks, a coin row, a Goomba, Mario."""
    game = MarioGame.flat(floor=13, mode=BIG)
    cells = game.cells
    cells[14:17, 10] = HILL_TOP
    cells[14:17, 11:13] = HILL_BODY
    cells[19:21, 10:13] = TUBE
    cells[6, 9], cells[7, 9], cells[8, 9] = BRICK, QUESTION_POWER, BRICK_COIN
    cells[10:13, 7] = COIN
    game.place_mario(3 * CELL + 8, 13 * CELL - 1.0, mode=BIG)
    game.add_enemy(GOOMBA, 12 * CELL + 8, 13 * CELL - 1.0)
    scene = Scene(game, 0, 24, top=4, rows=11)
    draw_cells(scene)
    draw_bodies(scene)
    caption = (
        "A stretch of a level: ground (brown), a hill (green top: Mario can stand on it and jump "
        "through it from below), a tube, a brick, a ?-block and a brick with a coin inside (Mario "
        "bumps them from below), free coins (yellow) and a Goomba (G). Mario (M) is big here; the "
        "exit is far to the right, at the level's last column."
    )
    return caption, scene.svg("A stretch of a Mario level")


def rings_picture() -> tuple[str, str]:
    """Small Mario with a Goomba in his close ring and one in the mid-range box."""
    game = MarioGame.flat(floor=13, mode=SMALL)
    game.place_mario(6 * CELL + 8, 13 * CELL - 1.0, mode=SMALL)
    game.add_enemy(GOOMBA, 7 * CELL + 8, 13 * CELL - 1.0)
    game.add_enemy(GOOMBA, 9 * CELL + 8, 13 * CELL - 1.0)
    state = observe(game)
    mx, my = mario_cell(game)
    scene = Scene(game, 1, 12, top=7, rows=8)
    draw_cells(scene)
    close = [(mx + dx, my + dy) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if (dx, dy) != (0, 0)]
    mid = [(mx + dx, my + dy) for dy in range(-3, 4) for dx in range(-3, 4) if max(abs(dx), abs(dy)) >= 2]
    outline_cells(scene, mid, dashed=True)
    outline_cells(scene, close)
    draw_bodies(scene)
    caption = (
        "The enemy rings around small Mario: the solid frames are the close ring, the dashed ones "
        f"the mid-range box. A Goomba right of him sets the close ring's 'right' bit: "
        f"state[CLOSE_ENEMIES] = {state[4]} ({', '.join(sorted(enemies_in(state[4])))}). The one "
        f"three cells away sets the mid ring's: state[MID_ENEMIES] = {state[5]} "
        f"({', '.join(sorted(enemies_in(state[5])))}). The nearest enemy's offset: "
        f"state[ENEMY_DX] = {state[8]}, state[ENEMY_DY] = {state[9]} (10 means 0; 21 would mean "
        "no enemy near). Big Mario is two cells tall: his rings are centred one row higher."
    )
    return caption, scene.svg("The enemy rings around Mario")


def obstacles_picture() -> tuple[str, str]:
    """Mario before a tube: the four cells right of him that the obstacle bits describe."""
    game = MarioGame.flat(floor=13, mode=SMALL)
    game.cells[7:9, 10:13] = TUBE
    game.place_mario(6 * CELL + 8, 13 * CELL - 1.0, mode=SMALL)
    state = observe(game)
    mx, my = mario_cell(game)
    scene = Scene(game, 1, 11, top=7, rows=8)
    draw_cells(scene)
    column = [(mx + 1, my - i) for i in range(4)]
    outline_cells(scene, column)
    for i, (cx, cy) in enumerate(column):
        text_at(scene, cx + 1.1, cy + 0.65, f"bit {i}")
    draw_bodies(scene)
    rows = obstacle_rows(state[7])
    caption = (
        "The obstacle bits: the four cells just right of Mario, from his feet (bit 0) up to three "
        f"rows above (bit 3), framed. A tube three cells high fills bits 0, 1 and 2: "
        f"state[OBSTACLES] = {state[7]}, obstacle_rows(state[OBSTACLES]) = {rows}. Bricks, blocks "
        "and tubes count; ground and hills do not."
    )
    return caption, scene.svg("The obstacle bits in front of Mario")


def actions_picture() -> tuple[str, str]:
    """The three keys and how the 12 actions combine them."""
    game = MarioGame.flat(floor=13, mode=FIRE)
    game.place_mario(5 * CELL + 8, 13 * CELL - 1.0, mode=FIRE)
    scene = Scene(game, 0, 11, top=8, rows=7)
    draw_cells(scene)
    draw_bodies(scene)
    mx, my = mario_cell(game)
    for dx, label in ((-3, "LEFT"), (1.4, "RIGHT")):
        text_at(scene, mx + dx, my + 0.6, label)
    text_at(scene, mx - 0.4, my - 2.2, "JUMP")
    text_at(scene, mx - 0.2, my + 1.8, "RUN (fire)")
    names = ", ".join(f"{a} {name}" for a, name in enumerate(ACTION_NAMES))
    caption = (
        "The actions: each is a choice of LEFT, RIGHT or neither, JUMP or not, and RUN or not "
        f"(RUN goes faster, and throws a fireball in fire mode, as here): {names}."
    )
    return caption, scene.svg("Mario's keys")


def mario_pictures() -> list[tuple[str, str]]:
    """(caption, svg) pairs of the Mario tutorial page."""
    return [level_picture(), rings_picture(), obstacles_picture(), actions_picture()]

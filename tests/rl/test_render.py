"""Frames as plain data and their SVG pictures: well-formed, titled, every piece where it stands."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.rl.domains import pursuit, soccer
from app.rl.render import (
    MARGIN,
    PURSUIT_CELL,
    SOCCER_CELL,
    frame_of,
    svg_of,
    tutorial_pictures,
)

SVG = "{http://www.w3.org/2000/svg}"

coord = st.integers(0, soccer.WIDTH - 1)
soccer_states = st.tuples(coord, coord, coord, coord, st.integers(0, 1)).filter(lambda s: s[:2] != s[2:4])
cell = st.tuples(st.integers(0, pursuit.SIZE - 1), st.integers(0, pursuit.SIZE - 1))
pursuit_positions = st.lists(cell, min_size=3, max_size=3, unique=True)


def parse(svg: str) -> ET.Element:
    root = ET.fromstring(svg)
    assert root.tag == SVG + "svg"
    title = root.find(SVG + "title")
    assert title is not None and title.text
    return root


def pieces(root: ET.Element, kind: str) -> list[ET.Element]:
    return [g for g in root.iter(SVG + "g") if g.get("class") == f"piece {kind}"]


def centre_cell(piece: ET.Element, origin_x: float, origin_y: float, size: int) -> tuple[int, int]:
    """The board cell a round piece is centred on."""
    circle = piece.find(SVG + "circle")
    assert circle is not None
    x = (float(circle.get("cx", "0")) - origin_x) / size - 0.5
    y = (float(circle.get("cy", "0")) - origin_y) / size - 0.5
    assert abs(x - round(x)) < 0.01 and abs(y - round(y)) < 0.01
    return round(x), round(y)


@given(soccer_states, st.integers(0, 81))
def test_any_soccer_position_draws_both_players_and_the_ball_in_their_cells(state, t) -> None:
    frame = frame_of("soccer", state, t=t)
    root = parse(svg_of("soccer-v1", frame))
    learner, opponent, ball = pieces(root, "learner"), pieces(root, "opponent"), pieces(root, "ball")
    assert (len(learner), len(opponent), len(ball)) == (1, 1, 1)
    origin = (MARGIN + SOCCER_CELL, MARGIN)
    assert centre_cell(learner[0], *origin, SOCCER_CELL) == state[:2]
    assert centre_cell(opponent[0], *origin, SOCCER_CELL) == state[2:4]
    title = root.find(SVG + "title")
    assert title is not None and f"column {state[0]}, row {state[1]}" in str(title.text)


@given(pursuit_positions, st.integers(0, 2))
def test_any_pursuit_position_draws_two_predators_and_the_prey(cells, caught_by) -> None:
    first, second, prey = cells
    if caught_by:  # the captor stands on the prey's cell
        first, second = (prey, second) if caught_by == 1 else (first, prey)
    frame = frame_of("pursuit", (first, second, prey), caught_by=caught_by)
    root = parse(svg_of("pursuit-v1", frame))
    predators = pieces(root, "predator")
    assert len(predators) == 2 and len(pieces(root, "prey")) == 1
    assert [centre_cell(p, MARGIN, MARGIN, PURSUIT_CELL) for p in predators] == [first, second]
    caught = [r for r in root.iter(SVG + "rect") if r.get("class") == "caught"]
    assert len(caught) == (1 if caught_by else 0)


def test_a_goal_puts_the_ball_in_the_goal_it_went_into() -> None:
    right_edge = MARGIN + SOCCER_CELL * (1 + soccer.WIDTH)
    for reward, inside in ((1, lambda x: x > right_edge), (-1, lambda x: x < MARGIN + SOCCER_CELL)):
        holder = (7, 3, 2, 2, 1) if reward > 0 else (5, 5, 0, 4, 0)
        root = parse(svg_of("soccer", frame_of("soccer", holder, reward=reward)))
        circle = pieces(root, "ball")[0].find(SVG + "circle")
        assert circle is not None and inside(float(circle.get("cx", "0")))


def test_a_frame_is_plain_data_with_action_names_and_its_extras() -> None:
    frame = frame_of(
        "soccer-v1", (1, 4, 6, 3, 0), t=2, action=soccer.RIGHT, opp_action=soccer.UP, first="opp", reward=0
    )
    assert frame == {
        "t": 2,
        "me": [1, 4],
        "opp": [6, 3],
        "ball": "opp",
        "action": "RIGHT",
        "opp_action": "UP",
        "first": "opp",
        "reward": 0,
    }
    chase = frame_of(
        "pursuit",
        ((0, 0), (5, 5), (3, 3)),
        t=1,
        actions=[pursuit.STAY, pursuit.LEFT],
        prey_action=pursuit.DOWN,
    )
    assert chase["actions"] == ["STAY", "LEFT"] and chase["prey_action"] == "DOWN"
    assert json.loads(json.dumps(chase)) == chase
    with pytest.raises(ValueError, match="chess"):
        frame_of("chess", (0, 0, 0, 0, 0))


def test_a_title_is_escaped_and_stays_readable() -> None:
    root = parse(svg_of("soccer", frame_of("soccer", (1, 4, 6, 3, 1)), title='Me & "them" <3'))
    title = root.find(SVG + "title")
    assert title is not None and title.text == 'Me & "them" <3'


@pytest.mark.parametrize(
    ("domain", "count", "kinds"),
    [
        ("soccer", 5, {"learner": 1, "opponent": 1, "ball": 1}),
        ("pursuit-v1", 6, {"predator": 2, "prey": 1}),
    ],
)
def test_tutorial_pictures_are_captioned_well_formed_svgs_of_legal_positions(domain, count, kinds) -> None:
    pictures = tutorial_pictures(domain)
    assert len(pictures) == count
    for caption, svg in pictures:
        assert len(caption) > 40
        root = parse(svg)
        assert {kind: len(pieces(root, kind)) for kind in kinds} == kinds


def test_the_state_pictures_say_the_numbers_the_rules_give() -> None:
    captions = [caption for caption, _ in tutorial_pictures("pursuit")]
    state = pursuit.observe((14, 4), (4, 13), (8, 10))
    assert any(str(state) in caption for caption in captions)
    soccer_captions = " ".join(caption for caption, _ in tutorial_pictures("soccer"))
    assert "(2, 5, 4, 1, 1)" in soccer_captions and "RIGHT" in soccer_captions


def test_the_pictures_have_the_players_canvas_size() -> None:
    # tests/js/replay.test.js pins the canvas of app/static/js/replay.js to the same sizes.
    sizes = {}
    for domain, state in (("soccer", (1, 4, 6, 3, 1)), ("pursuit", ((0, 0), (1, 1), (2, 2)))):
        root = parse(svg_of(domain, frame_of(domain, state)))
        sizes[domain] = (root.get("width"), root.get("height"))
    assert sizes == {"soccer": ("496", "408"), "pursuit": ("536", "536")}

"""SVG pictures of frames: well-formed, titled, every piece where it stands."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from app.rl.domains import pursuit, soccer
from app.rl.frames import frame_of
from app.tutorials.svg import MARGIN, PURSUIT_CELL, SOCCER_CELL, svg_of
from tests.app.tutorials.svg_reading import SVG, centre_cell, parse, pieces

coord = st.integers(0, soccer.WIDTH - 1)
soccer_states = st.tuples(coord, coord, coord, coord, st.integers(0, 1)).filter(lambda s: s[:2] != s[2:4])
cell = st.tuples(st.integers(0, pursuit.SIZE - 1), st.integers(0, pursuit.SIZE - 1))
pursuit_positions = st.lists(cell, min_size=3, max_size=3, unique=True)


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


def test_a_title_is_escaped_and_stays_readable() -> None:
    root = parse(svg_of("soccer", frame_of("soccer", (1, 4, 6, 3, 1)), title='Me & "them" <3'))
    title = root.find(SVG + "title")
    assert title is not None and title.text == 'Me & "them" <3'


def test_the_pictures_have_the_players_canvas_size() -> None:
    # tests/js/replay.test.js pins the canvas of app/static/js/replay.js to the same sizes.
    sizes = {}
    for domain, state in (("soccer", (1, 4, 6, 3, 1)), ("pursuit", ((0, 0), (1, 1), (2, 2)))):
        root = parse(svg_of(domain, frame_of(domain, state)))
        sizes[domain] = (root.get("width"), root.get("height"))
    assert sizes == {"soccer": ("496", "408"), "pursuit": ("536", "536")}

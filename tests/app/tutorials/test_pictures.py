"""The tutorial pictures: captioned, well-formed SVGs of legal positions, saying the rules' numbers."""

from __future__ import annotations

import pytest

from app.rl.domains import pursuit
from app.tutorials.pictures import tutorial_pictures
from tests.app.tutorials.svg_reading import parse, pieces


@pytest.mark.parametrize(
    ("domain", "count", "kinds"),
    [
        ("soccer", 5, {"learner": 1, "opponent": 1, "ball": 1}),
        ("pursuit-v1", 6, {"predator": 2, "prey": 1}),
        ("mario-v1", 4, {"mario": 1}),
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


def test_the_mario_pictures_show_their_pieces_and_say_the_numbers_the_rules_give() -> None:
    pictures = tutorial_pictures("mario")
    goombas = [len(pieces(parse(svg), "goomba")) for _, svg in pictures]
    assert goombas == [1, 2, 0, 0]
    level, rings, obstacles, actions = (caption for caption, _ in pictures)
    # A Goomba one cell right of small Mario: the close ring's bit 5 ("right"); one three
    # cells right: the mid ring's bit 5; 16 px away: trunc(16 / 13) + 10 = 11, same row 10.
    assert "state[CLOSE_ENEMIES] = 32 (right)" in rings and "state[MID_ENEMIES] = 32 (right)" in rings
    assert "state[ENEMY_DX] = 11, state[ENEMY_DY] = 10" in rings
    # A tube three cells high right of Mario's feet: bits 0, 1 and 2.
    assert "state[OBSTACLES] = 7" in obstacles and "[0, 1, 2]" in obstacles
    assert "11 RIGHT+JUMP+RUN" in actions and "exit" in level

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

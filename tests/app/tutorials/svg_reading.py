"""Reading the pictures back: the SVG root, its pieces and the cells they stand on."""

from __future__ import annotations

import xml.etree.ElementTree as ET

SVG = "{http://www.w3.org/2000/svg}"


def parse(svg: str) -> ET.Element:
    """The root of a well-formed, titled SVG picture."""
    root = ET.fromstring(svg)
    assert root.tag == SVG + "svg"
    title = root.find(SVG + "title")
    assert title is not None and title.text
    return root


def pieces(root: ET.Element, kind: str) -> list[ET.Element]:
    """The pieces of one kind (learner, opponent, ball, predator, prey)."""
    return [g for g in root.iter(SVG + "g") if g.get("class") == f"piece {kind}"]


def centre_cell(piece: ET.Element, origin_x: float, origin_y: float, size: int) -> tuple[int, int]:
    """The board cell a round piece is centred on."""
    circle = piece.find(SVG + "circle")
    assert circle is not None
    x = (float(circle.get("cx", "0")) - origin_x) / size - 0.5
    y = (float(circle.get("cy", "0")) - origin_y) / size - 0.5
    assert abs(x - round(x)) < 0.01 and abs(y - round(y)) < 0.01
    return round(x), round(y)

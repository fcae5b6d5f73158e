"""Line diffs of two texts, as pages show them (study files, a participant's code)."""

from __future__ import annotations

import difflib


def unified_lines(old: str, new: str, old_label: str, new_label: str) -> list[tuple[str, str]]:
    """The unified diff of two texts as (kind, line) pairs, kind one of "file", "hunk", "add",
    "remove" or "same"; empty when the texts are equal."""
    lines = difflib.unified_diff(old.splitlines(), new.splitlines(), old_label, new_label, lineterm="")
    return [(line_kind(line), line) for line in lines]


def line_kind(line: str) -> str:
    """What a unified diff's line is."""
    if line.startswith(("+++", "---")):
        return "file"
    if line.startswith("@@"):
        return "hunk"
    return {"+": "add", "-": "remove"}.get(line[:1], "same")

"""QRS from a participant's QR and QS files: both functions and their helpers in one file that
passes the QRS static check and computes what each file did; clashing helpers renamed in the
QS part with a record; clashes a rename cannot fix reported with their lines."""

from __future__ import annotations

from typing import Any

import pytest

from app.core.db import PROJECT_ROOT
from app.evaluations.merge import MergeError, merge_qrs
from app.rl.domains import soccer
from app.rl.hooks import check_source

REFERENCE = PROJECT_ROOT / "study_assets" / "reference"


def functions_of(source: str) -> dict[str, Any]:
    """The module's namespace after running it (the reference files import only the engine)."""
    namespace: dict[str, Any] = {}
    exec(compile(source, "<merged>", "exec"), namespace)
    return namespace


@pytest.mark.parametrize(
    ("domain", "qr", "qs"),
    [("pursuit", "qr_toward_prey.py", "qs_symmetry.py"), ("soccer", "qr_pbrs.py", "qs_shift_mirror.py")],
)
def test_the_reference_qr_and_qs_merge_into_a_valid_qrs_that_behaves_as_both(
    domain: str, qr: str, qs: str
) -> None:
    qr_source = (REFERENCE / domain / qr).read_text()
    qs_source = (REFERENCE / domain / qs).read_text()
    merged = merge_qrs(qr_source, qs_source)
    check_source(merged.source, "QRS", False)
    both, shaping_only, similar_only = (
        functions_of(merged.source),
        functions_of(qr_source),
        functions_of(qs_source),
    )
    state = (1, -2, 3, 1) if domain == "pursuit" else soccer.decode(1234)
    for action in range(4):
        assert both["shaping"](state, action, state) == shaping_only["shaping"](state, action, state)
        assert both["similar"](state, action) == similar_only["similar"](state, action)


QR = """
import math

SCALE = 0.5


def distance(state):
    return abs(state[2]) + abs(state[3])


def shaping(state, action, next_state):
    return SCALE * (distance(state) - distance(next_state))
"""

QS = """
import math

SCALE = 0.9


def distance(state):
    return math.hypot(state[2], state[3])


def similar(state, action):
    if distance(state) < 2:
        return [(state, action, SCALE)]
    return []
"""


def test_clashing_helpers_are_renamed_in_the_qs_part_and_identical_imports_kept_once() -> None:
    merged = merge_qrs(QR, QS)
    assert merged.renamed == {"SCALE": "SCALE_qs", "distance": "distance_qs"}
    assert merged.shared == ["math"]
    assert merged.source.count("import math") == 1
    assert "Renamed in the QS part: SCALE -> SCALE_qs, distance -> distance_qs" in merged.source
    both = functions_of(merged.source)
    state, moved = (0, 0, 1, 1), (0, 0, 0, 1)
    assert both["shaping"](state, 0, moved) == functions_of(QR)["shaping"](state, 0, moved) == 0.5
    assert both["similar"](state, 3) == functions_of(QS)["similar"](state, 3) == [(state, 3, 0.9)]


def test_a_parameter_named_like_a_clashing_helper_keeps_its_meaning() -> None:
    qs = QS.replace("def similar(state, action):", "def similar(state, action, SCALE=0.9):")
    both = functions_of(merge_qrs(QR, qs).source)
    assert both["similar"]((0, 0, 1, 0), 2) == [((0, 0, 1, 0), 2, 0.9)]


@pytest.mark.parametrize(
    ("qs", "found"),
    [
        (
            QS.replace("def distance(state):", "def distance(state):\n    global SCALE"),
            "rebinds it with global",
        ),
        (QS + "\nfrom math import *\n", "star import"),
        (QS + "\nx = globals()['distance']\n", "look names up by string"),
        (QS + "\ny = sorted([], key=None) if False else dict(SCALE=1)\n", "keyword argument"),
    ],
)
def test_clashes_a_rename_cannot_fix_are_reported_with_their_lines(qs: str, found: str) -> None:
    with pytest.raises(MergeError) as raised:
        merge_qrs(QR, qs)
    described = [clash.describe() for clash in raised.value.clashes]
    assert any(found in text and "QS file lines" in text for text in described), described
    assert all(
        clash.qs_lines and clash.qs_lines[0] > 0 for clash in raised.value.clashes if "QS" in clash.reason
    )


def test_files_without_their_function_or_that_do_not_parse_are_refused() -> None:
    with pytest.raises(MergeError, match="the QS file defines no similar"):
        merge_qrs(QR, QR)
    with pytest.raises(MergeError, match="the QR file does not parse: line 1"):
        merge_qrs("def shaping(:\n  pass\n", QS)
    with pytest.raises(MergeError, match="both files define shaping"):
        merge_qrs(QR, QS + "\ndef shaping(s, a, n):\n    return 1.0\n")

"""An agent's features come from its condition in one table: what it learns over, what it calls."""

from __future__ import annotations

import pytest

from app.rl.agents.config import (
    CONDITIONS,
    HOOKS_OF_CONDITION,
    SOCCER_LEARNER,
    AgentFeatures,
    AgentSpec,
    features_of,
)
from app.rl.hooks import required_functions


@pytest.mark.parametrize(
    ("condition", "features"),
    [
        ("Q", AgentFeatures()),
        ("QA", AgentFeatures(abstracts=True)),
        ("QR", AgentFeatures(uses_shaping=True)),
        ("QS", AgentFeatures(uses_similar=True)),
        ("QRS", AgentFeatures(uses_shaping=True, uses_similar=True)),
    ],
)
def test_each_condition_has_its_features(condition: str, features: AgentFeatures) -> None:
    assert features_of(condition) == features
    assert AgentSpec(condition, SOCCER_LEARNER).features == features
    assert features.needs_source == (condition != "Q")


def test_the_functions_a_condition_needs_follow_from_its_features() -> None:
    assert CONDITIONS == ("Q", "QA", "QR", "QS", "QRS")
    assert HOOKS_OF_CONDITION == {
        "Q": (),
        "QA": ("abstract",),
        "QR": ("shaping",),
        "QS": ("similar",),
        "QRS": ("shaping", "similar"),
    }
    assert required_functions("QA", tile_coding=True) == ("tiles",)
    assert required_functions("QR", tile_coding=True) == ("shaping",)


def test_an_unknown_condition_is_refused_and_features_are_not_logged() -> None:
    with pytest.raises(ValueError, match="unknown condition 'QX'"):
        features_of("QX")
    assert "features" not in AgentSpec("QRS", SOCCER_LEARNER).as_dict()

"""Mario's participant templates: each loads, and as written plays exactly as the Q agent."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.rl.agents.config import AgentSpec, MarioOptions
from app.rl.domains.registry import get_domain
from app.rl.hooks import check_source, load_hooks
from app.rl.training import new_trainer

TEMPLATES = Path(__file__).resolve().parents[2] / "study_assets" / "templates" / "mario"
MARIO = get_domain("mario-v1")


def scores(condition: str, source: str | None, seed: int) -> list[int]:
    hooks = load_hooks(source, condition, MARIO.rules) if source else None
    spec = AgentSpec(condition if source else "Q", MARIO.learner, MarioOptions())
    return new_trainer(MARIO, spec, hooks, np.random.default_rng(seed)).play(4).tolist()


@pytest.mark.parametrize("condition", ["QA", "QR", "QS", "QRS"])
def test_each_template_is_the_plain_agent_until_changed(condition: str) -> None:
    source = (TEMPLATES / f"{condition}.py").read_text()
    check_source(source, condition)
    assert scores(condition, source, 11) == scores("Q", None, 11)


def test_every_template_is_there() -> None:
    assert sorted(path.name for path in TEMPLATES.glob("*.py")) == ["QA.py", "QR.py", "QRS.py", "QS.py"]

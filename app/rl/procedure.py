"""A test or evaluation procedure, as plain data."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, kw_only=True)
class Procedure:
    """A test or evaluation procedure (built by keywords: four of its fields are counts of games)."""

    name: str
    """What studies and the command line call it: test, evaluate, evaluate-exp3."""
    train_games: int
    """Training games of one repetition."""
    batch_games: int
    """Training games between two points of the curve."""
    test_games: int
    """Greedy test games measured at each point; 0 scores the batch's own training games."""
    repetitions: int = 1
    """Independent agents trained, each from its own generator."""
    description: str = ""

    @property
    def points(self) -> int:
        """Points on the curve."""
        return self.train_games // self.batch_games

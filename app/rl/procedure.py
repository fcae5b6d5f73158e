"""A test or evaluation procedure, as plain data."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Procedure:
    """A test or evaluation procedure."""

    name: str
    train_games: int
    batch_games: int
    test_games: int
    repetitions: int = 1
    description: str = ""

    @property
    def points(self) -> int:
        """Points on the curve."""
        return self.train_games // self.batch_games

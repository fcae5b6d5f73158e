"""Questionnaire answers as checked on the server, the form errors that refuse them, and items' shape."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol


class LikertItemLike(Protocol):
    """What a Likert item needs to be shown and stored (the study file's LikertItem has it)."""

    @property
    def key(self) -> str: ...
    @property
    def text(self) -> str: ...
    @property
    def left(self) -> str: ...
    @property
    def right(self) -> str: ...
    @property
    def reverse_keyed(self) -> bool: ...


@dataclass(frozen=True)
class PairChoice:
    """One TLX pair as shown, and the scale chosen from it (None when skipped)."""

    position: int
    left: str
    right: str
    chosen: str | None

    def as_json(self) -> dict[str, Any]:
        """The choice as stored in TlxResponse.pair_choices."""
        return {"position": self.position, "left": self.left, "right": self.right, "chosen": self.chosen}


@dataclass(frozen=True)
class TlxAnswers:
    """A TLX page's answers: a rating (None when blank) per scale key, and the pairs if asked."""

    ratings: dict[str, int | None]
    choices: tuple[PairChoice, ...]


@dataclass(frozen=True)
class LikertValue:
    """One Likert item's answer as given, with where it was shown and how it is keyed."""

    item_key: str
    position: int
    raw_value: int | None
    reverse_keyed: bool

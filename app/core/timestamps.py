"""Instants as pages read them: ISO 8601 in UTC, written with a Z."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import overload


@overload
def iso_utc(moment: datetime) -> str: ...
@overload
def iso_utc(moment: None) -> None: ...
def iso_utc(moment: datetime | None) -> str | None:
    """An aware instant for a page's script (``2026-12-14T09:30:00Z``); None stays None."""
    if moment is None:
        return None
    return moment.astimezone(UTC).isoformat().replace("+00:00", "Z")

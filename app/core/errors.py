"""Errors the web side turns into clear answers for people, never tracebacks."""

from __future__ import annotations


class FormErrors(ValueError):
    """A submitted form's problems, by field: the page is shown again with them, answers kept."""

    def __init__(self, errors: dict[str, str]) -> None:
        super().__init__("; ".join(f"{name}: {message}" for name, message in errors.items()))
        self.errors = errors


class Conflict(Exception):
    """The request no longer fits the participant's state (their session was submitted, say)."""

    def __init__(self, message: str, redirect: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.redirect = redirect


class TooMany(Exception):
    """A rate limit was reached; ``retry_after`` seconds until the next attempt is allowed."""

    def __init__(self, message: str, retry_after: float) -> None:
        super().__init__(message)
        self.message = message
        self.retry_after = retry_after

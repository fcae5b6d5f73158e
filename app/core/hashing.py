"""Fingerprints of texts: the hex SHA-256 the platform stores beside code, consent texts and tokens."""

from __future__ import annotations

import hashlib


def text_sha256(text: str) -> str:
    """The hex SHA-256 of a text's UTF-8 bytes."""
    return hashlib.sha256(text.encode()).hexdigest()

"""The engine's version: stored with every run, so a result can be traced to the code that made it."""

from __future__ import annotations

import hashlib
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

ENGINE = Path(__file__).resolve().parent


def engine_hash() -> str:
    """A short hash of every source file of the engine."""
    digest = hashlib.sha256()
    for path in sorted(ENGINE.rglob("*.py")):
        digest.update(path.relative_to(ENGINE).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


@cache
def engine_version() -> str:
    """The package version and the engine's source hash, e.g. ``0.1.0+3f2a...``."""
    try:
        release = version("sasslab")
    except PackageNotFoundError:
        release = "0"
    return f"{release}+{engine_hash()}"

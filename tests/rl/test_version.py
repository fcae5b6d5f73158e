"""The engine's version hashes the engine's sources and nothing else: tutorial prose lives outside."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from app.rl import version
from app.rl.agents import jit
from app.tutorials import pictures

PYTHON_ONLY = shutil.ignore_patterns("__pycache__", "*.pyc")


def test_the_compile_cache_is_keyed_by_the_engine_hash() -> None:
    assert jit.cache_dir().name == version.engine_hash()


def test_the_tutorial_captions_live_outside_the_engine() -> None:
    assert not Path(pictures.__file__).resolve().is_relative_to(version.ENGINE)
    opening = pictures.tutorial_pictures("soccer")[0][0][:30]
    engine_sources = [path.read_text() for path in version.ENGINE.rglob("*.py")]
    assert not any(opening in source for source in engine_sources)


def test_rewording_a_caption_keeps_the_engine_hash_and_changing_the_engine_does_not(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    engine = tmp_path / "app" / "rl"
    tutorials = tmp_path / "app" / "tutorials"
    shutil.copytree(version.ENGINE, engine, ignore=PYTHON_ONLY)
    shutil.copytree(Path(pictures.__file__).parent, tutorials, ignore=PYTHON_ONLY)
    monkeypatch.setattr(version, "ENGINE", engine)
    before = version.engine_hash()
    caption_file = tutorials / "pictures.py"
    caption_file.write_text(caption_file.read_text().replace("The start of every game", "Every game starts"))
    assert version.engine_hash() == before
    frames = engine / "frames.py"
    frames.write_text(frames.read_text() + "\n# a changed engine\n")
    assert version.engine_hash() != before

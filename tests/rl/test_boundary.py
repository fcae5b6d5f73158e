"""The engine's boundary is checked: lint-imports fails as soon as app/rl imports the platform."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CONTRACT = "The engine does not import the rest of the platform"
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def copy_python_tree(source: Path, target: Path) -> None:
    """The package tree's Python files (and the folders holding them), nothing else."""

    def not_python(folder: str, names: list[str]) -> list[str]:
        return [
            name
            for name in names
            if name == "__pycache__" or not (name.endswith(".py") or (Path(folder) / name).is_dir())
        ]

    shutil.copytree(source, target, ignore=not_python)


@pytest.fixture
def project(tmp_path: Path) -> Path:
    """A copy of the packages and of pyproject.toml, to break without touching the real tree."""
    for package in ("app", "worker"):
        copy_python_tree(ROOT / package, tmp_path / package)
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def lint_imports(project: Path) -> subprocess.CompletedProcess[str]:
    """lint-imports on the copy: run there, importing the copy rather than the installed tree."""
    env = {**os.environ, "PYTHONPATH": str(project)}
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache", "--no-logo"],
        cwd=project,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_unchanged_tree_keeps_every_contract(project: Path) -> None:
    checked = lint_imports(project)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert f"{CONTRACT} KEPT" in checked.stdout


@pytest.mark.parametrize("forbidden", ["app.models", "app.tutorials.pictures"])
def test_an_engine_import_of_the_platform_breaks_the_engine_contract(project: Path, forbidden: str) -> None:
    procedure = project / "app" / "rl" / "procedure.py"
    procedure.write_text(procedure.read_text() + f"\nimport {forbidden}  # noqa: E402\n")
    checked = lint_imports(project)
    assert checked.returncode != 0
    assert f"{CONTRACT} BROKEN" in checked.stdout
    assert f"app.rl.procedure -> {forbidden}" in checked.stdout

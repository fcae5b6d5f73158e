"""Each reference agent's participant test, timed, beside an earlier revision's and Python hooks'.

A participant waits for their test run: this times that wait, in process on one core, for
every file in ``study_assets/reference`` and the baseline Q agent, with the participant's
functions compiled (or not) inside the timed run, as the platform does. ``--against REV``
measures the same agents on a git worktree of REV in the same run, so the two columns share
the machine's state; ``--python-hooks`` adds the run with the functions kept in Python.

    sasslab bench --references [--against REV] [--python-hooks]

Each agent is measured in a fresh process whose imports come from the tree measured
(``PYTHONPATH``); a first short run compiles the engine's loops, so the figure is the
participant's wait on a warm worker.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
AGENTS = (
    ("pursuit", "-", "Q", False),
    ("pursuit", "qr_toward_prey.py", "QR", False),
    ("pursuit", "qs_symmetry.py", "QS", False),
    ("pursuit", "qa_relative.py", "QA", False),
    ("pursuit", "qa_tiles_brys.py", "QA", True),
    ("soccer", "-", "Q", False),
    ("soccer", "qr_pbrs.py", "QR", False),
    ("soccer", "qs_shift_mirror.py", "QS", False),
    ("soccer", "qa_distance.py", "QA", False),
)
Log = Callable[..., None]

MEASURE = """
import json, os, sys, time
from pathlib import Path
os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
from app.rl.agents.config import PURSUIT_TILES_LEARNER, AgentSpec
from app.rl.domains.registry import get_domain
from app.rl.hooks import load_hooks
from app.rl.procedure import Procedure
from app.rl.training import get_procedure, run_procedure
domain_name, file_name, condition, tiles, compiled, assets = sys.argv[1:7]
tiles, compiled = tiles == "1", compiled == "1"
domain = get_domain(domain_name)
learner = PURSUIT_TILES_LEARNER if tiles else domain.learner
spec = AgentSpec(condition, learner, domain.default_options(), tile_coding=tiles)
source = None if file_name == "-" else (Path(assets) / domain_name / file_name).read_text()
def hooks():
    return load_hooks(source, condition, domain.rules, tile_coding=tiles) if source else None
run_procedure(domain, spec, hooks(), Procedure(name="warm", train_games=2, batch_games=1, test_games=1))
fresh = hooks()
started = time.perf_counter()
result = run_procedure(domain, spec, fresh, get_procedure(domain, "test"), seed=0, repetitions=1,
                       compiled_hooks=compiled)
seconds = time.perf_counter() - started
native = fresh.memo.get(f"native:{domain.id}") if fresh else None
print(json.dumps({"seconds": seconds, "env_steps": result.env_steps, "score": result.curves[0][-1],
                  "python_calls": fresh.calls if fresh else 0,
                  "compiled": sorted(native.addresses) if native else []}))
"""


def agent_name(domain: str, file_name: str, condition: str, tiles: bool) -> str:
    """How the table names an agent."""
    if file_name == "-":
        return f"{domain} {condition} (baseline)"
    return f"{domain} {condition} {file_name}" + (" (tile coding)" if tiles else "")


def measure(tree: Path, agent: tuple[str, str, str, bool], compiled: bool = True) -> dict[str, Any]:
    """One agent's participant test on the code of ``tree``, in a fresh process."""
    domain, file_name, condition, tiles = agent
    assets = ROOT / "study_assets" / "reference"  # the same files whatever the tree
    env = {**os.environ, "PYTHONPATH": str(tree)}
    args = [domain, file_name, condition, "1" if tiles else "0", "1" if compiled else "0", str(assets)]
    out = subprocess.run(
        [sys.executable, "-c", MEASURE, *args], cwd=tree, env=env, check=True, capture_output=True, text=True
    )
    figures: dict[str, Any] = json.loads(out.stdout.splitlines()[-1])
    return figures


def worktree(revision: str) -> Path:
    """A detached git worktree of ``revision`` in a temporary folder."""
    folder = Path(tempfile.mkdtemp(prefix="sasslab-bench-"))
    subprocess.run(
        ["git", "-C", str(ROOT), "worktree", "add", "--detach", "--force", str(folder), revision],
        check=True,
        capture_output=True,
    )
    return folder


def drop_worktree(folder: Path) -> None:
    """Remove a worktree made by ``worktree``."""
    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(folder)], check=False)


def run_reference_benchmarks(
    against: str | None = None, python_hooks: bool = False, log: Log = print
) -> dict[str, Any]:
    """Every reference agent's test: now, at ``against``, and with Python hooks, in one run."""
    before = worktree(against) if against else None
    rows: dict[str, Any] = {}
    try:
        for agent in AGENTS:
            name = agent_name(*agent)
            row: dict[str, Any] = {"now": measure(ROOT, agent)}
            if before is not None:
                row["before"] = measure(before, agent)
            if python_hooks and agent[1] != "-":
                row["python_hooks"] = measure(ROOT, agent, compiled=False)
            rows[name] = row
            log(describe(name, row))
    finally:
        if before is not None:
            drop_worktree(before)
    return {"against": against, "agents": rows}


def describe(name: str, row: dict[str, Any]) -> str:
    """One line of the table: the seconds of each column, and the score (equal unless changed)."""
    compiled = ", ".join(row["now"]["compiled"]) or "none"
    parts = [f"{name}: now {row['now']['seconds']:.2f} s (compiled: {compiled})"]
    if "before" in row:
        parts.append(f"before {row['before']['seconds']:.2f} s")
    if "python_hooks" in row:
        parts.append(f"Python hooks {row['python_hooks']['seconds']:.2f} s")
    same = all(column["score"] == row["now"]["score"] for column in row.values())
    parts.append(f"last point {row['now']['score']:.4g}" + ("" if same else " (differs between columns)"))
    return ", ".join(parts)

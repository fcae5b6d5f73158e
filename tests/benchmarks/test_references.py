"""The reference agents' benchmark: each agent measured in its own process, on a tree given."""

import subprocess

from benchmarks.references import ROOT, describe, drop_worktree, measure, worktree


def test_an_agent_is_measured_in_a_fresh_process_on_the_tree_given():
    figures = measure(ROOT, ("soccer", "qs_shift_mirror.py", "QS", False))
    assert figures["seconds"] > 0 and figures["env_steps"] > 1_000_000
    assert figures["python_calls"] > 0  # Soccer's functions stay in Python
    assert figures["compiled"] == []


def test_a_worktree_of_a_revision_holds_that_revisions_engine_and_is_removed():
    folder = worktree("HEAD")
    committed = subprocess.run(
        ["git", "-C", str(ROOT), "show", "HEAD:app/rl/engine.py"], check=True, capture_output=True, text=True
    ).stdout
    try:
        assert (folder / "app" / "rl" / "engine.py").read_text() == committed
    finally:
        drop_worktree(folder)
    assert not folder.exists()


def test_a_column_that_ends_elsewhere_is_flagged():
    same = {"seconds": 1.0, "score": 0.5, "compiled": ["similar"]}
    other = {**same, "seconds": 2.0, "score": 0.6}
    assert "differs" not in describe("x", {"now": same, "before": same})
    assert "differs" in describe("x", {"now": same, "before": other})
    assert "compiled: similar" in describe("x", {"now": same})

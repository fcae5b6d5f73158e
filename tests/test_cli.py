"""The sasslab command: train writes the documented JSON, and a participant error exits non-zero."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from app.cli import main

ATTACKS = Path(__file__).parent / "worker" / "sandbox" / "attacks"
SASSLAB = Path(sys.executable).parent / "sasslab"


def attack_line(name):
    lines = (ATTACKS / f"{name}.py").read_text().splitlines()
    return next(number for number, line in enumerate(lines, 1) if "# ATTACK" in line)


def run(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_train_writes_the_documented_json(tmp_path):
    out = tmp_path / "run.json"
    result = run("train", "soccer-v1", "Q", "--seed", "3", "--json", str(out))
    assert result.exit_code == 0
    data = json.loads(out.read_text())
    for key in (
        "domain",
        "condition",
        "procedure",
        "seed",
        "batches",
        "average",
        "asymptotic",
        "lower_is_better",
        "env_steps",
        "q_updates",
        "seconds",
        "error",
    ):
        assert key in data
    assert data["domain"] == "soccer-v1" and data["seed"] == 3 and data["error"] is None
    assert [b["games"] for b in data["batches"]] == list(range(50, 1001, 50))
    assert all(0.0 <= b["score"] <= 1.0 for b in data["batches"])
    assert data["asymptotic"] == data["batches"][-1]["score"]
    assert data["env_steps"] > 200_000


def test_train_mario_runs_the_participant_test_in_the_sandbox(tmp_path):
    out = tmp_path / "run.json"
    result = run("train", "mario", "Q", "--seed", "2", "--json", str(out))
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert (data["domain"], data["procedure"], data["error"]) == ("mario-v1", "test", None)
    assert [b["games"] for b in data["batches"]] == list(range(100, 7501, 100))
    assert data["lower_is_better"] is False and data["env_steps"] > 7500 * 100


def test_baselines_of_one_domain_write_only_its_files(tmp_path):
    result = run("baselines", "--domain", "soccer", "--repetitions", "1", "--out", str(tmp_path))
    assert result.exit_code == 0, result.output
    written = sorted(path.name for path in tmp_path.iterdir())
    assert written and all(name.startswith("soccer-v1-test") for name in written), written
    curve = json.loads((tmp_path / "soccer-v1-test.json").read_text())
    assert (curve["repetitions"], len(curve["batches"])) == (1, 20)
    refused = CliRunner().invoke(main, ["baselines", "--domain", "socer", "--out", str(tmp_path)])
    assert refused.exit_code != 0 and "unknown domain 'socer'" in refused.output


def test_a_broken_participant_file_exits_non_zero_with_its_line(tmp_path):
    agent = tmp_path / "agent.py"
    agent.write_text("def shaping(state, action, next_state):\n    return 1 / 0\n")
    out = tmp_path / "run.json"
    result = run("train", "pursuit", "QR", "--agent", str(agent), "--json", str(out))
    assert result.exit_code == 1
    error = json.loads(out.read_text())["error"]
    assert error["kind"] == "exception" and error["line"] == 2
    assert "ZeroDivisionError" in error["message"]


def test_a_condition_with_a_hook_needs_an_agent_file():
    result = CliRunner().invoke(main, ["train", "soccer", "QS"])
    assert result.exit_code != 0
    assert "needs the participant's source" in result.output


def test_unknown_option_names_are_refused():
    result = CliRunner().invoke(main, ["train", "soccer", "Q", "--option", "nonsense=true"])
    assert result.exit_code != 0
    assert "bootstrap_after_goal" in result.output


def test_train_in_the_sandbox_and_in_process_give_the_same_run(tmp_path):
    agent = tmp_path / "agent.py"
    agent.write_text("def shaping(state, action, next_state):\n    return 0.1 * next_state[4]\n")
    jailed, trusted = tmp_path / "jailed.json", tmp_path / "trusted.json"
    run("train", "soccer", "QR", "--agent", str(agent), "--seed", "4", "--json", str(jailed))
    run("train", "soccer", "QR", "--agent", str(agent), "--seed", "4", "--no-sandbox", "--json", str(trusted))
    assert json.loads(jailed.read_text())["batches"] == json.loads(trusted.read_text())["batches"]


def test_train_reports_a_limit_the_sandbox_enforced(tmp_path):
    agent = tmp_path / "agent.py"
    agent.write_text(
        "import os\n\ndef shaping(state, action, next_state):\n    os.system('true')\n    return 0.0\n"
    )
    out = tmp_path / "run.json"
    result = run("train", "soccer", "QR", "--agent", str(agent), "--json", str(out))
    assert result.exit_code == 1
    error = json.loads(out.read_text())["error"]
    assert (error["kind"], error["line"]) == ("forbidden", 4)


def test_without_bubblewrap_train_and_worker_refuse_and_say_how(monkeypatch):
    monkeypatch.setattr("worker.sandbox.jail.shutil.which", lambda name: None)
    monkeypatch.delenv("SASSLAB_DEV_ALLOW_UNSANDBOXED", raising=False)
    for args in (["train", "soccer", "Q"], ["worker"]):
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 1
        assert "apt-get install bubblewrap" in result.output
        assert "SASSLAB_DEV_ALLOW_UNSANDBOXED" in result.output


def test_train_ends_soon_after_a_flood_of_output(tmp_path):
    out = tmp_path / "run.json"
    agent = ATTACKS / "flood_unbroken_line.py"
    # A subprocess with a deadline: the regression was a command that never ended.
    done = subprocess.run(
        [str(SASSLAB), "train", "soccer", "QR", "--agent", str(agent), "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    assert done.returncode == 1, done.stderr[-2000:]
    error = json.loads(out.read_text())["error"]
    assert error["kind"] == "output_limit"
    # Where numba compiles the shaping, its print writes from compiled code, past the child's
    # counter: the supervisor's cap then ends the run, without the participant's line or text.
    assert error["line"] in (None, attack_line("flood_unbroken_line"))
    assert "printed more than" in done.stderr


def test_train_shows_printed_brackets_as_they_are(tmp_path):
    agent = tmp_path / "agent.py"
    agent.write_text("def shaping(state, action, next_state):\n    print('[/] [bold]x')\n    return 1 / 0\n")
    result = run("train", "soccer", "QR", "--agent", str(agent))
    assert result.exit_code == 1
    assert "[/] [bold]x" in result.output


def test_train_warms_a_cold_compile_cache_before_the_sandbox(monkeypatch):
    calls = []
    monkeypatch.setattr("app.rl.warmup.is_warm", lambda: False)
    monkeypatch.setattr("app.rl.warmup.warm_all", lambda: calls.append("warm") or 0.5)

    def sandboxed(*args, **kwargs):
        calls.append("sandbox")
        raise SystemExit(7)

    monkeypatch.setattr("worker.sandbox.supervisor.run_sandboxed", sandboxed)
    result = CliRunner().invoke(main, ["train", "soccer", "Q"])
    assert result.exit_code == 7
    assert calls == ["warm", "sandbox"]
    assert "compiling the engine into its cache" in result.output
    assert "engine compiled and cached in 0.5 s" in result.output


def test_train_does_not_warm_a_warm_cache(monkeypatch):
    monkeypatch.setattr("app.rl.warmup.is_warm", lambda: True)
    monkeypatch.setattr("app.rl.warmup.warm_all", lambda: pytest.fail("warmed a warm cache"))
    monkeypatch.setattr("worker.sandbox.supervisor.run_sandboxed", lambda *a, **k: sys.exit(7))
    assert CliRunner().invoke(main, ["train", "soccer", "Q"]).exit_code == 7


@pytest.mark.slow
@pytest.mark.skipif(
    os.environ.get("SASSLAB_SLOW_TESTS") != "1",
    reason="compiles the whole engine (minutes): SASSLAB_SLOW_TESTS=1",
)
def test_train_on_a_fresh_install_warms_the_cache_first(tmp_path):
    out = tmp_path / "run.json"
    env = {**os.environ, "SASSLAB_NUMBA_CACHE": str(tmp_path / "cache")}
    done = subprocess.run(
        [str(SASSLAB), "train", "soccer", "Q", "--json", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "compiling the engine into its cache" in done.stderr
    assert json.loads(out.read_text())["error"] is None
    assert list((tmp_path / "cache").glob("*/warm"))

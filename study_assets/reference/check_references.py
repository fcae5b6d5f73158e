"""Check the templates and reference agents: they load, they run, and how they score.

Run from the project root:

    .venv/bin/python study_assets/reference/check_references.py            # load + brief runs
    .venv/bin/python study_assets/reference/check_references.py --targets  # the comparisons

The brief runs train each file once (Soccer: 1,000 games, 1,000 test games every 50;
Pursuit: 3,000 games, batch means of 100) next to the baseline Q agent with the same seed.
``--python-hooks`` keeps the participant functions in Python (for engines that can also
compile them). ``--targets`` runs, for seeds 1, 2 and 3, the Soccer QS reference against Q under the
participant's test procedure (1,000 games, 10,000 test games every 50) and the Pursuit QR
reference against Q over 3,000 games.
"""

from __future__ import annotations

import argparse
import inspect
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from app.rl.agents.config import PURSUIT_TILES_LEARNER, AgentSpec  # noqa: E402
from app.rl.domains.registry import get_domain  # noqa: E402
from app.rl.hooks import check_source, load_hooks  # noqa: E402
from app.rl.training import Procedure, run_procedure  # noqa: E402

ASSETS = ROOT / "study_assets"
BRIEF = {
    "soccer": Procedure(name="brief", train_games=1000, batch_games=50, test_games=1000),
    "pursuit": Procedure(name="brief", train_games=3000, batch_games=100, test_games=0),
}
SOCCER_TEST = Procedure(name="test", train_games=1000, batch_games=50, test_games=10_000)
EXTRA: dict[str, object] = {}

# (domain, file, condition, tile coding)
FILES = [
    ("soccer", "templates/soccer/QA.py", "QA", False),
    ("soccer", "templates/soccer/QR.py", "QR", False),
    ("soccer", "templates/soccer/QS.py", "QS", False),
    ("soccer", "templates/soccer/QRS.py", "QRS", False),
    ("pursuit", "templates/pursuit/QA.py", "QA", False),
    ("pursuit", "templates/pursuit/QA_tiles.py", "QA", True),
    ("pursuit", "templates/pursuit/QR.py", "QR", False),
    ("pursuit", "templates/pursuit/QS.py", "QS", False),
    ("pursuit", "templates/pursuit/QRS.py", "QRS", False),
    ("soccer", "reference/soccer/qs_shift_mirror.py", "QS", False),
    ("soccer", "reference/soccer/qr_pbrs.py", "QR", False),
    ("soccer", "reference/soccer/qa_distance.py", "QA", False),
    ("pursuit", "reference/pursuit/qs_symmetry.py", "QS", False),
    ("pursuit", "reference/pursuit/qr_toward_prey.py", "QR", False),
    ("pursuit", "reference/pursuit/qa_tiles_brys.py", "QA", True),
    ("pursuit", "reference/pursuit/qa_relative.py", "QA", False),
]


def run(domain_name, path, condition, tiles, procedure, seed):
    """Train one agent (path None: the baseline Q agent); its RunResult."""
    domain = get_domain(domain_name)
    hooks = None
    if path is not None:
        source = (ASSETS / path).read_text()
        check_source(source, condition, tiles)
        hooks = load_hooks(source, condition, domain.rules, tile_coding=tiles)
    else:
        condition = "Q"
    learner = PURSUIT_TILES_LEARNER if tiles else domain.learner
    spec = AgentSpec(condition, learner, domain.default_options(), tile_coding=tiles)
    return run_procedure(domain, spec, hooks, procedure, seed=seed, **EXTRA)


def brief(seed: int) -> None:
    """Every file loads and runs; its scores next to the baseline's."""
    baseline = {name: run(name, None, "Q", False, BRIEF[name], seed) for name in BRIEF}
    for name, result in baseline.items():
        print(f"{name:8} {'Q (no hooks)':40} average {result.average:9.4f}  "
              f"asymptotic {result.asymptotic:9.4f}")
    for domain_name, path, condition, tiles in FILES:
        result = run(domain_name, path, condition, tiles, BRIEF[domain_name], seed)
        print(f"{domain_name:8} {path:40} average {result.average:9.4f}  "
              f"asymptotic {result.asymptotic:9.4f}  ({result.seconds:.1f} s)", flush=True)


def targets(seeds: list[int]) -> None:
    """Soccer QS against Q (participant test), Pursuit QR against Q (3,000 games)."""
    cases = [
        ("soccer", "reference/soccer/qs_shift_mirror.py", "QS", SOCCER_TEST),
        ("pursuit", "reference/pursuit/qr_toward_prey.py", "QR", BRIEF["pursuit"]),
    ]
    for domain_name, path, condition, procedure in cases:
        for seed in seeds:
            q = run(domain_name, None, "Q", False, procedure, seed)
            ref = run(domain_name, path, condition, False, procedure, seed)
            print(f"{domain_name:8} seed {seed}  Q average {q.average:9.4f} asymptotic "
                  f"{q.asymptotic:9.4f} | {condition} average {ref.average:9.4f} asymptotic "
                  f"{ref.asymptotic:9.4f}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", action="store_true", help="run the target comparisons")
    parser.add_argument("--seed", type=int, default=1, help="seed of the brief runs")
    parser.add_argument("--python-hooks", action="store_true",
                        help="call the participant functions in Python, never compiled")
    args = parser.parse_args()
    if args.python_hooks and "compiled_hooks" in inspect.signature(run_procedure).parameters:
        EXTRA["compiled_hooks"] = False
    if args.targets:
        targets([1, 2, 3])
    else:
        brief(args.seed)


if __name__ == "__main__":
    main()

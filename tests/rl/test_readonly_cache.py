"""A sandboxed run's compile cache is read-only: what the warm-up missed still compiles."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from app.rl.version import engine_hash

PROJECT = Path(__file__).resolve().parents[2]
# A similar with a bare [] needs the typed empty list's factory, compiled on first use.
PROBE = """
import json
from app.rl.domains.registry import get_domain
from app.rl.hooks import load_hooks
from app.rl.native import compile_hooks

source = '''
def similar(state, action):
    if action == 0:
        return []
    return [(state, action, 0.5)]
'''
domain = get_domain("pursuit-v1")
native = compile_hooks(load_hooks(source, "QS", domain.rules), domain)
print(json.dumps({"compiled": sorted(native.addresses), "reasons": native.reasons}))
"""


def test_a_function_missing_from_a_read_only_cache_compiles_in_memory(tmp_path: Path) -> None:
    folder = tmp_path / engine_hash()
    folder.mkdir()
    environment = {**os.environ, "SASSLAB_NUMBA_CACHE": str(tmp_path), "SASSLAB_NUMBA_CACHE_READONLY": "1"}
    done = subprocess.run(
        [sys.executable, "-c", PROBE],
        env=environment,
        cwd=PROJECT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    answer = json.loads(done.stdout.strip().splitlines()[-1])
    assert answer == {"compiled": ["similar"], "reasons": {}}
    assert not [path for path in folder.rglob("*") if path.is_file()], "nothing is written to the cache"


MARIO_PROBE = """
import json
import numpy as np
from app.rl.domains.mario import kernel_learn
from app.rl.domains.registry import get_domain
from app.rl.runs import RunRequest, agent_spec
from app.rl.training import new_trainer

domain = get_domain("mario-v1")
agent = new_trainer(domain, agent_spec(RunRequest("mario-v1", "Q"), domain), None, np.random.default_rng(3))
agent.play(2, learning=True)
agent.play(1, learning=False)
stats = kernel_learn.play.stats
print(json.dumps({"hits": sum(stats.cache_hits.values()), "misses": sum(stats.cache_misses.values())}))
"""


def test_the_warm_up_leaves_mario_s_learning_loop_in_the_cache() -> None:
    # Sandboxed runs may not write the cache: a loop the warm-up missed would compile in
    # every participant's run (minutes for Mario's), so the warm cache must already hold it.
    environment = {**os.environ, "SASSLAB_NUMBA_CACHE_READONLY": "1"}
    done = subprocess.run(
        [sys.executable, "-c", MARIO_PROBE],
        env=environment,
        cwd=PROJECT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.strip().splitlines()[-1]) == {"hits": 1, "misses": 0}

"""Compile every compiled path once, so that numba's disk cache is full before anyone waits."""

from __future__ import annotations

import time

import numpy as np

from app.rl.agents.config import AgentSpec
from app.rl.agents.jit import cache_dir
from app.rl.agents.tables import RAW, grown, new_cache
from app.rl.domains.registry import DOMAINS, DomainSpec
from app.rl.engine import worth_compiling
from app.rl.hooks import load_hooks
from app.rl.native import compile_hooks
from app.rl.training import new_trainer

WARM_MARK = "warm"
"""The file warm_all leaves in the cache folder of the engine version it compiled."""


def is_warm() -> bool:
    """Whether warm_all has filled this engine version's compile cache (sandboxed runs only read it)."""
    return (cache_dir() / WARM_MARK).is_file()


def warm_all(mark: bool = True) -> float:
    """Play a few games of every domain, learning and greedy; the seconds it took.

    ``mark=False`` for a sandboxed child: it only loads the cache, which it may not write.
    """
    started = time.perf_counter()
    for domain in DOMAINS.values():
        spec = AgentSpec("Q", domain.learner, domain.default_options())
        trainer = new_trainer(domain, spec, None, np.random.default_rng(0))
        trainer.play(1, learning=True)
        trainer.play(1, learning=False)
        if domain.trainer is not None:
            warm_own_hooks(domain)
    cache = new_cache(8, RAW, shaping=True, similar=True)
    cache.used[:] = cache.shape_keys.size
    grown(cache, 1)
    warm_native()
    if mark:
        mark_warm()
    return time.perf_counter() - started


def warm_own_hooks(domain: DomainSpec) -> None:
    """A game of a domain's own agent with Python hooks (what they call back compiles too)."""
    hooks = load_hooks(warm_source(domain), "QRS", domain.rules)
    spec = AgentSpec("QRS", domain.learner, domain.default_options())
    new_trainer(domain, spec, hooks, np.random.default_rng(0)).play(1, learning=True)


def warm_source(domain: DomainSpec) -> str:
    """WARM_SOURCE for the domain's state shape."""
    return WARM_SOURCE.format(state=", ".join(["0"] * len(domain.decode(0))))


def mark_warm() -> None:
    """Record that the cache is full: only after every path compiled, so a killed warm-up is redone."""
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    (folder / WARM_MARK).touch()


def warm_native() -> None:
    """Compile the cached parts of the participant-function compiler (codecs, pair store,
    tile numbering) for the domains whose hooks are compiled."""
    for domain in DOMAINS.values():
        if domain.trainer is not None or not worth_compiling(domain):
            continue  # a domain's own agent keeps the hooks in Python
        compile_hooks(load_hooks(warm_source(domain), "QRS", domain.rules), domain)
        compile_hooks(load_hooks(WARM_TILES, "QA", domain.rules, tile_coding=True), domain)


WARM_SOURCE = """
def shaping(state, action, next_state):
    return 0.0


def similar(state, action):
    if action == 4:
        return []  # compiles the typed empty list's factory (native.EMPTY_PAIRS)
    return [(state, action, 0.5), (({state}), 0, 0.25)]
"""


WARM_TILES = """
def tiles(state):
    return [(0, state[0] // 4), (1, state[1] // 4)]
"""

"""The study's procedures as data, run batch by batch; scores and the beneficial verdict.

A procedure trains for ``train_games`` games in batches of ``batch_games``. After each
batch the point of the curve is either the mean result of ``test_games`` greedy games
played without learning, shaping or similarity, or (``test_games == 0``) the mean result of
the batch's own training games. Every repetition draws from its own generator, spawned
from the run's seed, so a run is reproducible bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from app.rl.agents.config import AgentSpec
from app.rl.agents.tables import HookCache
from app.rl.domains.registry import DomainSpec
from app.rl.engine import Trainer
from app.rl.hooks import Hooks
from app.rl.memo import Memo
from app.rl.procedure import Procedure


class Agent(Protocol):
    """What a procedure trains and tests: the engine's Trainer, or a domain's own agent."""

    cache: HookCache

    def play(self, n_games: int, learning: bool) -> np.ndarray: ...

    @property
    def env_steps(self) -> int: ...

    @property
    def q_updates(self) -> int: ...

    def memo(self, repetition: int) -> Memo:
        """Every answer of the participant's functions so far (a recording run's)."""
        ...


@dataclass(frozen=True)
class Batch:
    """One point of one repetition's curve, as it becomes ready."""

    repetition: int
    games: int
    score: float


@dataclass
class RunResult:
    """A finished run: the curve (mean over repetitions), its scores and its costs."""

    domain: str
    condition: str
    procedure: str
    seed: int
    lower_is_better: bool
    curves: list[list[float]] = field(default_factory=list)
    games: list[int] = field(default_factory=list)
    env_steps: int = 0
    q_updates: int = 0
    hook_calls: int = 0
    seconds: float = 0.0
    agent: dict[str, Any] = field(default_factory=dict)

    @property
    def mean_curve(self) -> list[float]:
        """Mean over repetitions at each point."""
        return [float(v) for v in np.mean(np.array(self.curves), axis=0)] if self.curves else []

    @property
    def stderr_curve(self) -> list[float]:
        """Standard error over repetitions at each point (0 with one repetition)."""
        if len(self.curves) < 2:
            return [0.0] * len(self.games)
        data = np.array(self.curves)
        return [float(v) for v in data.std(axis=0, ddof=1) / math.sqrt(len(self.curves))]

    @property
    def average(self) -> float:
        """Average score: the mean of the curve's points."""
        return float(np.mean(self.curves)) if self.curves else math.nan

    @property
    def asymptotic(self) -> float:
        """Asymptotic score: the mean over repetitions of the last point."""
        return float(np.mean([c[-1] for c in self.curves])) if self.curves else math.nan

    def as_dict(self) -> dict[str, Any]:
        """The run as plain data (the ``--json`` output)."""
        return {
            "domain": self.domain,
            "condition": self.condition,
            "procedure": self.procedure,
            "seed": self.seed,
            "repetitions": len(self.curves),
            "batches": [
                {"games": g, "score": s, "stderr": e}
                for g, s, e in zip(self.games, self.mean_curve, self.stderr_curve, strict=True)
            ],
            "curves": self.curves,
            "average": self.average,
            "asymptotic": self.asymptotic,
            "lower_is_better": self.lower_is_better,
            "env_steps": self.env_steps,
            "q_updates": self.q_updates,
            "hook_calls": self.hook_calls,
            "seconds": self.seconds,
            "agent": self.agent,
            "error": None,
        }


def batch_sizes(domain: DomainSpec, spec: AgentSpec, procedure: Procedure) -> tuple[int, int]:
    """Training and test games per batch, honouring the study code's off-by-one option."""
    short = int(getattr(spec.options, "short_batches", False))
    test = procedure.test_games - short if procedure.test_games else 0
    return procedure.batch_games - short, test


def iter_repetition(
    domain: DomainSpec,
    spec: AgentSpec,
    hooks: Hooks | None,
    procedure: Procedure,
    rng: np.random.Generator,
    repetition: int = 0,
    trainer_out: list[Agent] | None = None,
    compiled_hooks: bool = True,
    memoise: bool = False,
    cache: HookCache | None = None,
) -> Iterator[Batch]:
    """One repetition of a procedure, yielding each point as soon as it is measured."""
    trainer = new_trainer(domain, spec, hooks, rng, compiled_hooks, memoise, cache)
    if trainer_out is not None:
        trainer_out.append(trainer)
    train, test = batch_sizes(domain, spec, procedure)
    for point in range(procedure.points):
        results = trainer.play(train, learning=True)
        if test:
            results = trainer.play(test, learning=False)
        games = (point + 1) * procedure.batch_games
        yield Batch(repetition, games, domain.score(results))


def new_trainer(
    domain: DomainSpec,
    spec: AgentSpec,
    hooks: Hooks | None,
    rng: np.random.Generator,
    compiled_hooks: bool = True,
    memoise: bool = False,
    cache: HookCache | None = None,
) -> Agent:
    """The agent one repetition trains: the domain's own, else the engine's dense Trainer."""
    if domain.trainer is not None:
        agent: Agent = domain.trainer(domain, spec, hooks, rng, memoise=memoise)
        return agent
    return Trainer(domain, spec, hooks, rng, compiled_hooks, memoise=memoise, cache=cache)


def repetition_rngs(seed: int, repetitions: int) -> list[np.random.Generator]:
    """Independent generators for each repetition, the same for a seed whatever the count."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(repetitions)]


def iter_run(
    domain: DomainSpec,
    spec: AgentSpec,
    hooks: Hooks | None,
    procedure: Procedure,
    seed: int = 0,
    repetitions: int | None = None,
    compiled_hooks: bool = True,
    first: int = 0,
    trained: list[Agent] | None = None,
    memoise: bool = False,
    caches: Callable[[int], HookCache] | None = None,
    on_trained: Callable[[int, Agent], None] | None = None,
    hooks_of: Callable[[int], Any] | None = None,
) -> Generator[Batch, None, RunResult]:
    """Every repetition, yielding each point as it comes; returns the whole run.

    ``first`` skips that many repetitions: repetition k of a seed is the same whether it
    runs alone (``first=k, repetitions=1``, as evaluations fan out) or among all of them.
    ``trained``, when given, holds the last finished repetition's agent (one at a time: a
    Pursuit agent's tables are large). ``memoise`` keeps every hook answer and
    ``on_trained`` sees each repetition's agent as it finishes (a recording run);
    ``caches`` gives each repetition's hook cache (a trusted replay, see ``app.rl.memo``);
    ``hooks_of`` each repetition's functions in place of ``hooks`` (Mario's trusted replay).
    """
    count = repetitions or procedure.repetitions
    result = RunResult(
        domain=domain.id,
        condition=spec.condition,
        procedure=procedure.name,
        seed=seed,
        lower_is_better=domain.lower_is_better,
        agent=spec.as_dict(),
    )
    result.games = [(p + 1) * procedure.batch_games for p in range(procedure.points)]
    started = time.perf_counter()
    for index, rng in enumerate(repetition_rngs(seed, first + count)[first:], start=first):
        trainers: list[Agent] = []
        curve = []
        repetition = iter_repetition(
            domain,
            spec,
            hooks_of(index) if hooks_of else hooks,
            procedure,
            rng,
            repetition=index,
            trainer_out=trainers,
            compiled_hooks=compiled_hooks,
            memoise=memoise,
            cache=caches(index) if caches else None,
        )
        for batch in repetition:
            curve.append(batch.score)
            yield batch
        result.curves.append(curve)
        if on_trained is not None:
            on_trained(index, trainers[0])
        if trained is not None:
            trained[:] = trainers
        result.env_steps += trainers[0].env_steps
        result.q_updates += trainers[0].q_updates
    result.hook_calls = hooks.calls if hooks else 0
    result.seconds = time.perf_counter() - started
    return result


def run_procedure(
    domain: DomainSpec,
    spec: AgentSpec,
    hooks: Hooks | None,
    procedure: Procedure,
    seed: int = 0,
    repetitions: int | None = None,
    on_batch: Callable[[Batch], None] | None = None,
    compiled_hooks: bool = True,
) -> RunResult:
    """Run every repetition; ``on_batch`` sees each point as it comes.

    ``compiled_hooks=False`` keeps the participant's functions in Python (same results).
    """
    runner = iter_run(
        domain, spec, hooks, procedure, seed=seed, repetitions=repetitions, compiled_hooks=compiled_hooks
    )
    return finished(runner, on_batch)


def finished(
    runner: Generator[Batch, None, RunResult], on_batch: Callable[[Batch], None] | None = None
) -> RunResult:
    """Run ``runner`` to its end, ``on_batch`` seeing each point; the whole run."""
    while True:
        try:
            batch = next(runner)
        except StopIteration as done:
            result: RunResult = done.value
            return result
        if on_batch:
            on_batch(batch)


def beneficial(candidate: RunResult, baseline: RunResult) -> bool:
    """Beneficial: better than the same-procedure baseline on average or asymptotic score."""
    sign = -1.0 if candidate.lower_is_better else 1.0
    return (
        sign * (candidate.average - baseline.average) > 0
        or sign * (candidate.asymptotic - baseline.asymptotic) > 0
    )


def get_procedure(domain: DomainSpec, name: str) -> Procedure:
    """A domain's procedure by name (test, evaluate, evaluate-exp3)."""
    if name not in domain.procedures:
        raise KeyError(f"{domain.id} has no procedure {name!r}; known: {sorted(domain.procedures)}")
    return domain.procedures[name]

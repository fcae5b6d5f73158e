"""A run as plain data in and plain data out: what the command line and a sandbox child use.

``RunRequest.from_dict`` checks a JSON-like request and says exactly what is wrong;
``stream`` yields one ``{"type": "batch", ...}`` per point as it is measured, then one
``{"type": "result", ...}`` with the whole run, or with ``error`` set when the
participant's code failed (never a platform traceback). A request with ``replay`` set
also gets, in a successful result, ``"replay"``: one greedy game of the trained agent
(``app.rl.replay``; frames as ``app.rl.frames`` describes them).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import KW_ONLY, asdict, dataclass, field, fields, replace
from typing import Any, BinaryIO

from app.rl.agents.config import CONDITIONS, PURSUIT_TILES_LEARNER, AgentSpec, features_of
from app.rl.domains.registry import DomainSpec, get_domain
from app.rl.engine import Trainer
from app.rl.hooks import HookError, Hooks, load_hooks
from app.rl.memo import start_memo, write_memo
from app.rl.replay import play_replay, replay_rng
from app.rl.training import Agent, Batch, RunResult, get_procedure, iter_run


@dataclass(frozen=True)
class RunRequest:
    """Everything needed to run (and re-run exactly) one agent by one procedure.

    The domain and condition may be given by position; every other field by keyword.
    """

    domain: str
    condition: str
    _: KW_ONLY
    source: str | None = None
    """The participant's file; None for the baseline Q agent."""
    procedure: str = "test"
    seed: int = 0
    repetitions: int | None = None
    tile_coding: bool = False
    lam: float | None = None
    options: dict[str, bool] = field(default_factory=dict)
    compiled_hooks: bool = True
    first_repetition: int = 0
    """Start at this repetition of the seed (one repetition of an evaluation runs alone)."""
    replay: bool = False
    """After training, record one greedy game of the last repetition's agent."""
    memo: bool = False
    """Keep every answer of the participant's functions and send each repetition's, as a
    ``Memo``, for a process that never ran their code to score the run (final evaluations)."""

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunRequest:
        """A request from plain data; ValueError naming the first problem."""
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ValueError(f"unknown fields {unknown}; known: {sorted(known)}")
        for name in ("domain", "condition"):
            if not isinstance(data.get(name), str):
                raise ValueError(f"{name} must be a string")
        request = cls(**data)
        request.check()
        return request

    def check(self) -> None:
        """Raise ValueError unless every field makes sense."""
        domain = get_domain_or_error(self.domain)
        if self.condition.upper() not in CONDITIONS:
            raise ValueError(f"condition must be one of {list(CONDITIONS)}, not {self.condition!r}")
        if features_of(self.condition.upper()).needs_source and not isinstance(self.source, str):
            raise ValueError(f"condition {self.condition} needs the participant's source")
        if self.tile_coding and not domain.tile_coding:
            raise ValueError(f"{domain.id} has no tile coding (tile_coding must be false)")
        if self.procedure not in domain.procedures:
            raise ValueError(f"procedure must be one of {sorted(domain.procedures)}")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ValueError("seed must be a non-negative integer")
        if self.repetitions is not None and (not isinstance(self.repetitions, int) or self.repetitions < 1):
            raise ValueError("repetitions must be a positive integer")
        if not isinstance(self.first_repetition, int) or self.first_repetition < 0:
            raise ValueError("first_repetition must be a non-negative integer")
        for name in ("replay", "memo", "compiled_hooks", "tile_coding"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false")
        if self.lam is not None and not (isinstance(self.lam, int | float) and 0 <= self.lam < 1):
            raise ValueError("lam must be a number in [0, 1)")
        option_names = {f.name for f in fields(domain.options_type)}
        for name, value in self.options.items():
            if name not in option_names or not isinstance(value, bool):
                raise ValueError(
                    f"option {name!r}: expected one of {sorted(option_names)} with a true/false value"
                )

    def as_dict(self) -> dict[str, Any]:
        """The request as plain data (stored with every run)."""
        return asdict(self)


def get_domain_or_error(name: str) -> DomainSpec:
    """The domain, or ValueError with the known names."""
    try:
        return get_domain(name)
    except KeyError as error:
        raise ValueError(error.args[0]) from None


def agent_spec(request: RunRequest, domain: DomainSpec) -> AgentSpec:
    """The learner and options the request asks for."""
    learner = PURSUIT_TILES_LEARNER if request.tile_coding else domain.learner
    if request.lam is not None:
        learner = learner.with_(lam=float(request.lam), trace_cutoff=1e-9)
    study_options: Any = domain.default_options()
    return AgentSpec(
        condition=request.condition.upper(),
        learner=learner,
        options=replace(study_options, **request.options),
        tile_coding=request.tile_coding,
    )


def load(request: RunRequest, domain: DomainSpec, filename: str = "agent.py") -> Hooks | None:
    """The participant's functions, checked (HookError on a mistake)."""
    if request.source is None or not features_of(request.condition.upper()).needs_source:
        return None
    return load_hooks(
        request.source,
        request.condition.upper(),
        domain.rules,
        tile_coding=request.tile_coding,
        filename=filename,
    )


def error_result(request: RunRequest, domain: DomainSpec, error: HookError) -> dict[str, Any]:
    """The result of a run that ended in the participant's error."""
    return {
        "type": "result",
        "domain": domain.id,
        "condition": request.condition.upper(),
        "procedure": request.procedure,
        "seed": request.seed,
        "batches": [],
        "average": None,
        "asymptotic": None,
        "lower_is_better": domain.lower_is_better,
        "env_steps": 0,
        "q_updates": 0,
        "hook_calls": 0,
        "seconds": 0.0,
        "error": {
            "kind": error.kind,
            "message": error.message,
            "line": error.line,
            "function": error.function,
        },
    }


def stream(
    request: RunRequest, filename: str = "agent.py", memo_out: BinaryIO | None = None
) -> Iterator[dict[str, Any]]:
    """Batch records as they are measured, then the result record.

    With ``request.memo``, each repetition's memo goes to ``memo_out`` as it finishes.
    """
    domain = get_domain(request.domain)
    trained: list[Agent] = []
    recording = request.memo and memo_out is not None
    try:
        if request.memo and memo_out is not None:
            start_memo(memo_out)
        hooks = load(request, domain, filename)
        runner = iter_run(
            domain,
            agent_spec(request, domain),
            hooks,
            get_procedure(domain, request.procedure),
            seed=request.seed,
            repetitions=request.repetitions,
            compiled_hooks=request.compiled_hooks,
            first=request.first_repetition,
            trained=trained if request.replay else None,
            memoise=request.memo,
            on_trained=memo_writer(memo_out) if recording else None,
        )
        while True:
            try:
                batch = next(runner)
            except StopIteration as done:
                record = {"type": "result", **done.value.as_dict()}
                if request.replay and trained:
                    record["replay"] = replay_of(request, done.value, trained[-1])
                yield record
                return
            yield batch_record(batch)
    except HookError as error:
        yield error_result(request, domain, error)


def memo_writer(out: BinaryIO | None) -> Callable[[int, Agent], None]:
    """What sends each finished repetition's memo to ``out``."""

    def send(repetition: int, trainer: Agent) -> None:
        if out is not None:
            write_memo(out, trainer.memo(repetition))

    return send


def replay_of(request: RunRequest, result: RunResult, trainer: Agent) -> dict[str, Any]:
    """One greedy game of the last repetition's agent, from a generator of the run's seed."""
    repetition = request.first_repetition + len(result.curves) - 1
    rng = replay_rng(request.seed, repetition)
    domain = get_domain(request.domain)
    if domain.replay is not None:
        return domain.replay(trainer, rng)
    assert isinstance(trainer, Trainer), "a domain with its own agent records its own replay"
    return play_replay(trainer, rng).as_dict()


def batch_record(batch: Batch) -> dict[str, Any]:
    """One batch as plain data."""
    return {"type": "batch", "repetition": batch.repetition, "games": batch.games, "score": batch.score}

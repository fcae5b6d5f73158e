"""Scores from a recorded run's memos, computed without the participant's code (see ``app.rl.memo``).

``replay_run`` plays every repetition again from the run's seed, each from a cache rebuilt
from its memo, with no hooks: the compiled loop reads every answer from the cache, so the
curve it gives is the one the participant's functions earn. ``check_reported`` holds the
curves the run reported against it.
"""

from __future__ import annotations

from collections.abc import Generator, Iterator

from app.rl.domains.mario.memo import MemoHooks
from app.rl.domains.registry import get_domain
from app.rl.engine import feature_mode
from app.rl.hooks import HookError
from app.rl.memo import CacheShape, Memo, MemoError, cache_from_memo
from app.rl.runs import RunRequest, agent_spec
from app.rl.training import Batch, RunResult, get_procedure, iter_run


def replay_run(request: RunRequest, memos: Iterator[Memo]) -> Generator[Batch, None, RunResult]:
    """The run replayed from its memos, point by point; MemoError if they cannot give it."""
    domain = get_domain(request.domain)
    spec = agent_spec(request, domain)
    features = spec.features
    shape = CacheShape.of(domain, feature_mode(spec), features.uses_shaping, features.uses_similar)

    def cache_of(repetition: int):  # type: ignore[no-untyped-def]
        return cache_from_memo(next_memo(repetition), shape)

    def hooks_of(repetition: int) -> MemoHooks:
        return MemoHooks(next_memo(repetition))

    def next_memo(repetition: int) -> Memo:
        memo = next(memos, None)
        if memo is None:
            raise MemoError(f"the record ends before repetition {repetition}")
        if memo.repetition != repetition:
            raise MemoError(f"the record has repetition {memo.repetition} where {repetition} was due")
        return memo

    own_agent = domain.trainer is not None  # answers keyed by state, replayed through stand-ins
    runner = iter_run(
        domain,
        spec,
        None,
        get_procedure(domain, request.procedure),
        seed=request.seed,
        repetitions=request.repetitions,
        first=request.first_repetition,
        caches=None if own_agent else cache_of,
        hooks_of=hooks_of if own_agent else None,
    )
    try:
        result: RunResult = yield from runner
    except HookError as error:
        if error.kind == "memory_limit":
            raise
        raise MemoError("the replay reached an input the record has no answer for") from None
    if next(memos, None) is not None:
        raise MemoError("the record has more repetitions than the run")
    return result


def check_reported(trusted: RunResult, reported: object) -> None:
    """MemoError unless the reported curves are the replay's, point for point."""
    if reported != trusted.curves:
        raise MemoError("the scores the run reported are not the scores its functions' answers give")

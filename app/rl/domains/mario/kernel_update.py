"""The study code's Mario QS(lambda) update, an option (``similar_next_action``, off by default).

The study's code asked for the similar pairs of the state it had just left and gave each of
them the NEXT action, the one just chosen in the new state, instead of the pair's own
action (STUDY.md section 7): the similarity function's actions were silently discarded.
It needs that action before the update, so with the option the loop chooses first and
updates after, as that code did; the choice is made on the weights before the update.
A game's last update has no next action: its pairs keep the action taken.
"""

from __future__ import annotations

from app.rl.agents.jit import hot
from app.rl.agents.kernels import (
    C_ACTIONS,
    FAILED,
    OK,
    P_ALPHA,
    P_LAMBDA,
    apply_traces,
    credit,
    similar_pairs,
    td_error,
)


@hot
def update_with_next_action(learner, cache, cfg, par, s, a, reward, s2, terminal, a_next, vals, rows, cbs):  # type: ignore[no-untyped-def]
    """td_update of QS, each similar pair's state taken with ``a_next``. OK or FAILED."""
    n_actions = cfg[C_ACTIONS]
    ok, delta = td_error(learner, cache, cfg, par, s, a, reward, s2, terminal, vals, rows, cbs)
    if not ok:
        return FAILED
    alpha = par[P_ALPHA]
    traced = par[P_LAMBDA] > 0.0
    if credit(learner, cache, cfg, s, a, 1.0, alpha, delta, traced, rows, cbs) != OK:
        return FAILED
    keys, sigmas, off, n = similar_pairs(cache, cfg, s, a, cbs)
    if n < 0:
        return FAILED
    for j in range(off, off + n):
        if (
            credit(
                learner, cache, cfg, keys[j] // n_actions, a_next, sigmas[j], alpha, delta, traced, rows, cbs
            )
            != OK
        ):
            return FAILED
    if traced:
        apply_traces(learner, alpha * delta)
    return OK

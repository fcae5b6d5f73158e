"""The compiled learner updates against hand-computed values (STUDY.md section 1)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.rl.agents import kernels
from app.rl.agents.config import SOCCER_LEARNER, AgentSpec, SoccerOptions
from app.rl.agents.tables import EMPTY, LIVE_TRACES, MAX_TILES
from app.rl.domains import soccer
from app.rl.domains.registry import SOCCER
from app.rl.engine import Trainer
from app.rl.hooks import load_hooks

ALPHA, GAMMA = SOCCER_LEARNER.alpha, SOCCER_LEARNER.gamma
S = (1, 4, 6, 3, 1)
S2 = (2, 4, 6, 3, 1)
S3 = (5, 5, 2, 2, 0)
S4 = (0, 0, 7, 7, 1)
S5 = (3, 6, 3, 2, 0)


def similar_source(pairs: dict) -> str:
    """A participant file whose ``similar`` answers from a fixed table."""
    return f"PAIRS = {pairs!r}\n\ndef similar(state, action):\n    return PAIRS.get((state, action), [])\n"


class Rig:
    """A soccer Trainer's arrays, to drive single updates by hand."""

    def __init__(self, condition="Q", pairs=None, lam=0.0, cutoff=0.001, hooks=None):
        if condition == "QS" and hooks is None:
            hooks = load_hooks(similar_source(pairs or {}), "QS", SOCCER.rules)
        learner = SOCCER_LEARNER.with_(lam=lam, trace_cutoff=cutoff)
        self.trainer = Trainer(
            SOCCER, AgentSpec(condition, learner, SoccerOptions()), hooks, np.random.default_rng(0)
        )
        self.hooks = hooks
        self.learner = self.trainer.learners[0]
        self.q = self.learner.q
        self.vals = np.empty(soccer.N_ACTIONS)
        self.rows = np.empty(MAX_TILES, dtype=np.int64)

    def update(self, s, a, reward, s2, terminal=False):
        t = self.trainer
        fault = getattr(t.cache, "fault", None)
        if fault is not None:  # a clean fault flag, as the Trainer's loop starts with
            fault[:] = 0
        status = kernels.td_update(
            self.learner,
            t.cache,
            t.cfg,
            t.par,
            soccer.encode(s),
            a,
            reward,
            soccer.encode(s2),
            terminal,
            self.vals,
            self.rows,
            t.bridge.addresses,
        )
        assert status == kernels.OK, t.bridge.error
        return status

    def choose(self, greedy: bool):
        kernels.after_choice(self.learner, self.trainer.par, greedy)

    def trace(self, s, a) -> float:
        """e(s, a), 0 when untraced (checking the trace arrays agree)."""
        flat = soccer.encode(s) * soccer.N_ACTIONS + a
        pos = self.learner.tr_pos[flat]
        if pos == EMPTY:
            return 0.0
        assert pos < self.learner.counters[LIVE_TRACES]
        assert self.learner.tr_index[pos] == flat
        return float(self.learner.tr_e[pos])

    def live(self) -> int:
        return int(self.learner.counters[LIVE_TRACES])

    def value(self, s, a) -> float:
        return float(self.q[soccer.encode(s), a])

    def set(self, s, values):
        self.q[soccer.encode(s)] = values


def changed(before: np.ndarray, after: np.ndarray) -> set[tuple[int, int]]:
    return {(int(r), int(c)) for r, c in zip(*np.nonzero(before != after), strict=True)}


def cell(s, a):
    return (soccer.encode(s), a)


# --- one-step Q and QS -----------------------------------------------------------------


def test_q_update_by_hand():
    rig = Rig()
    rig.set(S, [0.0, 0.0, 0.0, 0.2, 0.0])
    rig.set(S2, [0.1, 0.5, -0.3, 0.0, 0.2])
    before = rig.q.copy()
    rig.update(S, 3, 1.0, S2)
    delta = 1.0 + GAMMA * 0.5 - 0.2  # 1.25
    assert rig.value(S, 3) == pytest.approx(0.2 + ALPHA * delta, abs=1e-15)
    assert changed(before, rig.q) == {cell(S, 3)}


def test_q_update_terminal_does_not_bootstrap():
    rig = Rig()
    rig.set(S, [0.0, 0.0, 0.0, 0.2, 0.0])
    rig.set(S2, [0.1, 0.5, -0.3, 0.0, 0.2])
    rig.update(S, 3, -1.0, S2, terminal=True)
    assert rig.value(S, 3) == pytest.approx(0.2 + ALPHA * (-1.0 - 0.2), abs=1e-15)


def test_qs_update_by_hand():
    rig = Rig("QS", {(S, 3): [(S2, 0, 0.5)]})
    rig.set(S, [0.0, 0.0, 0.0, 0.2, 0.0])
    rig.set(S2, [0.1, 0.5, -0.3, 0.0, 0.2])
    before = rig.q.copy()
    rig.update(S, 3, 1.0, S2)
    delta = 1.0 + GAMMA * 0.5 - 0.2  # from the table before the update
    assert rig.value(S, 3) == pytest.approx(0.325, abs=1e-15)
    assert rig.value(S2, 0) == pytest.approx(0.1 + ALPHA * 0.5 * delta, abs=1e-15)
    assert rig.value(S2, 0) == pytest.approx(0.1625, abs=1e-15)  # not 0.15625 (delta recomputed)
    assert changed(before, rig.q) == {cell(S, 3), cell(S2, 0)}


def test_qs_similar_pair_on_the_bootstrap_maximum():
    # The similar pair is the max of s2: delta is still the one from before any change.
    rig = Rig("QS", {(S, 3): [(S2, 1, 1.0)]})
    rig.set(S, [0.0, 0.0, 0.0, 0.2, 0.0])
    rig.set(S2, [0.1, 0.5, -0.3, 0.0, 0.2])
    rig.update(S, 3, 1.0, S2)
    assert rig.value(S2, 1) == pytest.approx(0.5 + ALPHA * 1.25, abs=1e-15)
    assert rig.value(S, 3) == pytest.approx(0.2 + ALPHA * 1.25, abs=1e-15)


def test_qs_several_pairs_own_pair_repeats_and_zero_sigma():
    pairs = {(S, 3): [(S2, 0, 0.5), (S2, 0, 0.3), (S, 3, 0.9), (S, 1, 0.25), (S3, 4, 0.0), (S4, 2, 1.0)]}
    rig = Rig("QS", pairs)
    rig.set(S, [0.0, 0.0, 0.0, 0.2, 0.0])
    rig.set(S2, [0.1, 0.5, -0.3, 0.0, 0.2])
    before = rig.q.copy()
    rig.update(S, 3, 1.0, S2)
    delta = 1.25
    # The pair itself once with sigma 1; repeats keep the largest sigma; sigma 0 ignored.
    assert rig.value(S, 3) == pytest.approx(0.2 + ALPHA * delta, abs=1e-15)
    assert rig.value(S2, 0) == pytest.approx(0.1 + ALPHA * 0.5 * delta, abs=1e-15)
    assert rig.value(S, 1) == pytest.approx(ALPHA * 0.25 * delta, abs=1e-15)
    assert rig.value(S4, 2) == pytest.approx(ALPHA * delta, abs=1e-15)
    assert changed(before, rig.q) == {cell(S, 3), cell(S2, 0), cell(S, 1), cell(S4, 2)}


def test_qs_answers_are_cached_and_reused():
    rig = Rig("QS", {(S, 3): [(S2, 0, 0.5)]})
    rig.update(S, 3, 1.0, S2)
    first = rig.value(S2, 0)
    rig.update(S, 3, 1.0, S2)
    assert rig.hooks.calls <= 1  # the Python function at most once (none if compiled)
    # Second update: Q(S,3) = 0.1, max Q(S2) = 0.05 -> delta = 1 + 0.045 - 0.1.
    assert rig.value(S2, 0) == pytest.approx(first + ALPHA * 0.5 * (1 + GAMMA * 0.05 - 0.1), abs=1e-15)


def test_q_condition_ignores_the_similar_table():
    # Only QS/QRS agents spread updates.
    rig = Rig("Q")
    before = rig.q.copy()
    rig.update(S, 3, 1.0, S2)
    assert changed(before, rig.q) == {cell(S, 3)}


# --- Watkins Q(lambda) -----------------------------------------------------------------


LAM = 0.5
GL = GAMMA * LAM  # 0.45


def test_traces_decay_after_a_greedy_action():
    rig = Rig(lam=LAM)
    rig.update(S, 3, 1.0, S2)  # delta 1: e(S,3) = 1
    assert rig.value(S, 3) == pytest.approx(ALPHA * 1.0, abs=1e-15)
    assert rig.trace(S, 3) == 1.0 and rig.live() == 1
    rig.choose(greedy=True)
    assert rig.trace(S, 3) == pytest.approx(GL, abs=1e-15)
    before = rig.q.copy()
    rig.update(S2, 1, 0.5, S3)  # Q(S2,1) = 0, max Q(S3) = 0: delta 0.5
    delta2 = 0.5
    assert rig.trace(S2, 1) == 1.0 and rig.live() == 2
    assert rig.value(S2, 1) == pytest.approx(ALPHA * delta2, abs=1e-15)
    assert rig.value(S, 3) == pytest.approx(ALPHA + ALPHA * delta2 * GL, abs=1e-15)
    assert changed(before, rig.q) == {cell(S, 3), cell(S2, 1)}
    rig.choose(greedy=True)
    assert rig.trace(S, 3) == pytest.approx(GL * GL, abs=1e-15)
    assert rig.trace(S2, 1) == pytest.approx(GL, abs=1e-15)


def test_an_exploratory_action_cuts_the_traces():
    rig = Rig(lam=LAM)
    rig.update(S, 3, 1.0, S2)
    rig.choose(greedy=True)
    rig.update(S2, 1, 0.5, S3)
    rig.choose(greedy=False)
    assert rig.live() == 0
    assert rig.trace(S, 3) == 0.0 and rig.trace(S2, 1) == 0.0
    assert np.all(rig.learner.tr_pos == EMPTY)
    before = rig.q.copy()
    rig.update(S3, 2, 1.0, S4)
    assert changed(before, rig.q) == {cell(S3, 2)}
    assert rig.value(S3, 2) == pytest.approx(ALPHA, abs=1e-15)


def test_replacing_traces():
    rig = Rig(lam=LAM)
    rig.update(S, 3, 0.0, S2)
    rig.choose(greedy=True)
    rig.update(S, 3, 0.0, S2)
    assert rig.trace(S, 3) == 1.0  # replaced, not 1 + 0.45
    assert rig.live() == 1


def test_traces_below_the_cutoff_are_dropped():
    # gamma * lambda = 0.45: 1 -> 0.45 -> 0.2025 -> 0.091; with cut-off 0.1 the third goes.
    rig = Rig(lam=LAM, cutoff=0.1)
    rig.update(S, 3, 1.0, S2)
    rig.choose(greedy=True)
    rig.update(S2, 1, 1.0, S3)
    rig.choose(greedy=True)
    assert rig.trace(S, 3) == pytest.approx(0.2025, abs=1e-15)
    rig.choose(greedy=True)
    assert rig.trace(S, 3) == 0.0
    assert rig.trace(S2, 1) == pytest.approx(0.2025, abs=1e-15)
    assert rig.live() == 1
    before = rig.q.copy()
    rig.update(S3, 0, 1.0, S4)
    assert changed(before, rig.q) == {cell(S2, 1), cell(S3, 0)}


def test_decay_traces_compacts_the_live_list():
    rig = Rig("QS", {(S, 3): [(S2, 0, 0.3), (S3, 1, 0.9)]}, lam=LAM)
    rig.update(S, 3, 1.0, S4)  # e: S,3 = 1; S2,0 = 0.3; S3,1 = 0.9
    assert rig.live() == 3
    kernels.decay_traces(rig.learner, 0.5, 0.2)  # 0.5, 0.15 (dropped), 0.45
    assert rig.live() == 2
    assert rig.trace(S, 3) == 0.5 and rig.trace(S3, 1) == 0.45
    assert rig.trace(S2, 0) == 0.0
    # A dropped trace can come back.
    kernels.set_trace(rig.learner, rig.trainer.cfg, soccer.encode(S2), 0, 0.7)
    assert rig.trace(S2, 0) == 0.7 and rig.live() == 3
    kernels.clear_traces(rig.learner)
    assert rig.live() == 0 and np.all(rig.learner.tr_pos == EMPTY)


def test_after_choice_does_nothing_without_lambda():
    rig = Rig(lam=0.0)
    rig.update(S, 3, 1.0, S2)
    rig.choose(greedy=False)
    assert rig.live() == 0  # one-step learners keep no traces at all
    assert rig.value(S, 3) == pytest.approx(ALPHA, abs=1e-15)


# --- QS(lambda) ------------------------------------------------------------------------


def test_qs_lambda_marks_similar_pairs_with_sigma():
    rig = Rig("QS", {(S, 3): [(S2, 0, 0.6), (S3, 4, 0.0), (S, 3, 0.5)]}, lam=LAM)
    rig.set(S, [0.0, 0.0, 0.0, 0.2, 0.0])
    rig.set(S2, [0.1, 0.5, -0.3, 0.0, 0.2])
    before = rig.q.copy()
    rig.update(S, 3, 1.0, S2)
    delta = 1.25
    assert rig.trace(S, 3) == 1.0 and rig.trace(S2, 0) == 0.6
    assert rig.live() == 2  # no trace for a sigma-0 pair
    assert rig.value(S, 3) == pytest.approx(0.2 + ALPHA * delta, abs=1e-15)
    assert rig.value(S2, 0) == pytest.approx(0.1 + ALPHA * delta * 0.6, abs=1e-15)
    assert changed(before, rig.q) == {cell(S, 3), cell(S2, 0)}


def test_qs_lambda_keeps_the_larger_trace():
    pairs = {(S, 3): [(S2, 0, 0.6)]}
    # An older trace above sigma is kept: e(S2,0) = 1 -> 0.45... below 0.6 -> raised to 0.6.
    rig = Rig("QS", pairs, lam=LAM)
    rig.update(S2, 0, 0.0, S3)  # e(S2,0) = 1
    rig.choose(greedy=True)  # 0.45
    rig.update(S, 3, 0.0, S4)
    assert rig.trace(S2, 0) == 0.6
    # With lambda 0.9: 1 -> 0.81 stays above 0.6.
    rig = Rig("QS", pairs, lam=0.9)
    rig.update(S2, 0, 0.0, S3)
    rig.choose(greedy=True)
    rig.update(S, 3, 0.0, S4)
    assert rig.trace(S2, 0) == pytest.approx(GAMMA * 0.9, abs=1e-15)
    # Without decay the old trace of 1 stays 1.
    rig = Rig("QS", pairs, lam=LAM)
    rig.update(S2, 0, 0.0, S3)
    rig.update(S, 3, 0.0, S4)
    assert rig.trace(S2, 0) == 1.0


def test_qs_lambda_applies_delta_to_every_trace():
    rig = Rig("QS", {(S, 3): [(S2, 0, 0.6)]}, lam=LAM)
    rig.update(S5, 4, 0.0, S4)  # e(S5,4) = 1, delta 0
    rig.choose(greedy=True)  # 0.45
    rig.update(S, 3, 1.0, S4)  # delta 1
    assert rig.value(S5, 4) == pytest.approx(ALPHA * GL, abs=1e-15)
    assert rig.value(S, 3) == pytest.approx(ALPHA, abs=1e-15)
    assert rig.value(S2, 0) == pytest.approx(ALPHA * 0.6, abs=1e-15)


STATE = st.builds(soccer.decode, st.integers(0, soccer.N_STATES - 1))
EXPERIENCE = st.tuples(
    STATE, st.integers(0, 4), st.sampled_from([0.0, 1.0, -1.0, 0.3]), STATE, st.booleans(), st.booleans()
)
SIMILAR_BY_RULE = """
def similar(state, action):
    me_x, me_y, opp_x, opp_y, ball = state
    pairs = [((me_x, 7 - me_y, opp_x, 7 - opp_y, ball), (1, 0, 2, 3, 4)[action], 0.5)]
    if me_x < 7 and opp_x < 7:
        pairs.append(((me_x + 1, me_y, opp_x + 1, opp_y, ball), action, 0.25))
    return pairs
"""


RULE_HOOKS = load_hooks(SIMILAR_BY_RULE, "QS", SOCCER.rules)  # loaded once: compiled once


def rule_rig(lam: float, cutoff: float) -> Rig:
    return Rig("QS", lam=lam, cutoff=cutoff, hooks=RULE_HOOKS)


@settings(max_examples=30, deadline=None)
@given(st.lists(EXPERIENCE, min_size=1, max_size=25))
def test_qs_lambda_with_vanishing_lambda_is_one_step_qs(experiences):
    # lambda = 0 is the one-step rule; a lambda whose decay falls below the cut-off at once
    # must give the same table.
    one_step = rule_rig(0.0, 0.001)
    traced = rule_rig(1e-12, 1e-9)
    for s, a, r, s2, terminal, greedy in experiences:
        one_step.update(s, a, r, s2, terminal)
        traced.update(s, a, r, s2, terminal)
        one_step.choose(greedy)
        traced.choose(greedy)
        assert traced.live() == 0
    np.testing.assert_allclose(traced.q, one_step.q, rtol=1e-12, atol=1e-15)


def test_one_step_qs_matches_a_reference_over_a_sequence():
    # A plain-Python QS-learner fed the same experiences gives the same table.
    rig = rule_rig(0.0, 0.001)
    hooks = load_hooks(SIMILAR_BY_RULE, "QS", SOCCER.rules)
    reference: dict[tuple[int, int], float] = {}
    gen = np.random.default_rng(4)

    def q(s, a):
        return reference.get((soccer.encode(s), a), 0.0)

    states = [soccer.decode(int(i)) for i in gen.integers(0, soccer.N_STATES, size=12)]
    for _ in range(400):
        s, s2 = states[gen.integers(12)], states[gen.integers(12)]
        a = int(gen.integers(5))
        r = float(gen.choice([0.0, 1.0, -1.0]))
        terminal = bool(gen.random() < 0.1)
        target = r if terminal else r + GAMMA * max(q(s2, b) for b in range(5))
        delta = target - q(s, a)
        updates = {(soccer.encode(s), a): 1.0}
        for s3, a3, sigma in hooks.similar(s, a):
            key = (soccer.encode(s3), a3)
            if key != (soccer.encode(s), a) and sigma > updates.get(key, 0.0):
                updates[key] = sigma
        for key, sigma in updates.items():
            reference[key] = reference.get(key, 0.0) + ALPHA * sigma * delta
        rig.update(s, a, r, s2, terminal)
    expected = np.zeros_like(rig.q)
    for (row, a), value in reference.items():
        expected[row, a] = value
    np.testing.assert_allclose(rig.q, expected, rtol=1e-12, atol=1e-15)
    assert np.count_nonzero(rig.q) > 20

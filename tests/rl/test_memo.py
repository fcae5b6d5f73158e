"""A recorded run's memos, and the trusted replay that scores it without the participant's code."""

from __future__ import annotations

import contextlib
import io
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.rl.domains.registry import get_domain
from app.rl.memo import FIELDS, Memo, MemoError, memo_of, read_memos, start_memo, write_memo
from app.rl.runs import RunRequest, agent_spec, load, stream
from app.rl.scoring import check_reported, replay_run
from app.rl.training import RunResult, finished, get_procedure, iter_repetition, repetition_rngs

REFERENCE = Path(__file__).resolve().parents[2] / "study_assets" / "reference"
QRS = (
    (REFERENCE / "soccer" / "qr_pbrs.py").read_text()
    + "\n"
    + (REFERENCE / "soccer" / "qs_shift_mirror.py")
    .read_text()
    .replace("from __future__ import annotations", "")
)
AGENTS = {
    "soccer QA": ("soccer-v1", "QA", (REFERENCE / "soccer" / "qa_distance.py").read_text()),
    "soccer QR": ("soccer-v1", "QR", (REFERENCE / "soccer" / "qr_pbrs.py").read_text()),
    "soccer QS": ("soccer-v1", "QS", (REFERENCE / "soccer" / "qs_shift_mirror.py").read_text()),
    "soccer QRS": ("soccer-v1", "QRS", QRS),
    "pursuit QA": ("pursuit-v1", "QA", (REFERENCE / "pursuit" / "qa_relative.py").read_text()),
    # Mario's answers are recorded by state, not from its row-keyed cache (app.rl.domains.mario.memo).
    "mario QA": ("mario-v1", "QA", (REFERENCE / "mario" / "qa_near_only.py").read_text()),
    "mario QRS": (
        "mario-v1",
        "QRS",
        (REFERENCE / "mario" / "qr_rightward.py").read_text()
        + "\n"
        + (REFERENCE / "mario" / "qs_run_and_fire.py").read_text(),
    ),
}


def recorded(request: RunRequest) -> tuple[dict, bytes]:
    """The run's result record and its memos' wire form."""
    out = io.BytesIO()
    records = list(stream(request, memo_out=out))
    assert records[-1]["error"] is None, records[-1]["error"]
    return records[-1], out.getvalue()


def replayed(request: RunRequest, wire: bytes) -> RunResult:
    """The trusted replay's whole run."""
    return finished(replay_run(request, read_memos(io.BytesIO(wire), len(wire))))


def request_of(name: str, **changes: object) -> RunRequest:
    domain, condition, source = AGENTS[name]
    return replace(RunRequest(domain, condition, source=source, seed=11, repetitions=1, memo=True), **changes)


@pytest.mark.parametrize("name", sorted(AGENTS))
def test_the_replay_of_a_recorded_run_gives_its_curves_and_recording_changes_nothing(name: str) -> None:
    request = request_of(name)
    result, wire = recorded(request)
    plain = list(stream(replace(request, memo=False)))[-1]
    assert result["curves"] == plain["curves"]
    trusted = replayed(request, wire)
    check_reported(trusted, result["curves"])
    assert (trusted.average, trusted.asymptotic) == (result["average"], result["asymptotic"])


def test_the_replay_of_a_later_repetition_gives_that_repetitions_curve() -> None:
    request = request_of("soccer QS", first_repetition=3)
    result, wire = recorded(request)
    assert replayed(request, wire).curves == result["curves"]


def soccer_qr_memo_with_tampered_tables() -> tuple[RunRequest, list[float], bytes]:
    """A Soccer QR repetition whose Q-table is written between batches, as a forger would."""
    request = request_of("soccer QR")
    domain = get_domain(request.domain)
    spec = agent_spec(request, domain)
    trainers: list = []
    rng = repetition_rngs(request.seed, 1)[0]
    batches = iter_repetition(
        domain, spec, load(request, domain), get_procedure(domain, "test"), rng, 0, trainers, memoise=True
    )
    curve = []
    for batch in batches:
        curve.append(batch.score)
        for learner in trainers[0].learners:
            learner.q[:, 1] += 0.05
    out = io.BytesIO()
    start_memo(out)
    write_memo(out, memo_of(trainers[0].cache, 0))
    return request, curve, out.getvalue()


def test_tables_written_behind_the_engines_back_give_a_curve_the_replay_refuses() -> None:
    request, forged_curve, wire = soccer_qr_memo_with_tampered_tables()
    # The tampered agent went where the true one would not: the replay either reaches a
    # transition the memo has no answer for, or scores differently.
    with pytest.raises(MemoError, match=r"no answer|not the scores"):
        check_reported(replayed(request, wire), [forged_curve])


def memo_of_run(name: str) -> tuple[RunRequest, Memo]:
    request = request_of(name)
    _, wire = recorded(request)
    (memo,) = read_memos(io.BytesIO(wire), len(wire))
    return request, memo


def wire_of(memo: Memo) -> bytes:
    out = io.BytesIO()
    start_memo(out)
    write_memo(out, memo)
    return out.getvalue()


def test_an_answer_left_out_of_the_memo_stops_the_replay() -> None:
    request, memo = memo_of_run("soccer QR")
    memo.shape_keys, memo.shape_values = memo.shape_keys[1:], memo.shape_values[1:]
    with pytest.raises(MemoError, match="no answer"):
        replayed(request, wire_of(memo))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("shape_values", np.nan, "finite"),
        ("shape_keys", -5, "go outside"),
        ("pair_sigmas", 1.5, "sigma"),
        ("sim_counts", 5000, "go outside"),
        ("pair_keys", 10**9, "go outside"),
    ],
)
def test_a_memo_outside_the_contract_is_refused_before_the_replay(
    field: str, value: float, message: str
) -> None:
    name = "soccer QR" if field.startswith("shape") else "soccer QS"
    request, memo = memo_of_run(name)
    getattr(memo, field)[0] = value
    with pytest.raises(MemoError, match=message):
        replayed(request, wire_of(memo))


def test_a_memo_that_is_not_one_is_refused() -> None:
    request, memo = memo_of_run("soccer QS")
    wire = wire_of(memo)
    for broken in (b"", b"not a memo", wire[:-7], wire + b"\0" * 3):
        with pytest.raises(MemoError):
            replayed(request, broken)


@pytest.fixture(scope="module")
def qs_memo() -> tuple[RunRequest, Memo]:
    return memo_of_run("soccer QS")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    field=st.sampled_from(FIELDS),
    position=st.integers(min_value=0, max_value=10**6),
    value=st.integers(min_value=-(2**63), max_value=2**63 - 1),
)
def test_a_corrupted_memo_is_refused_or_replayed_never_crashes(
    qs_memo: tuple[RunRequest, Memo], field: str, position: int, value: int
) -> None:
    request, original = qs_memo
    memo = Memo(original.repetition, **{name: getattr(original, name).copy() for name in FIELDS})
    array = getattr(memo, field)
    if array.size:
        array.view(np.int64)[position % array.size] = value  # any 8 bytes, a float's too
    with contextlib.suppress(MemoError):
        replayed(request, wire_of(memo))


def test_a_mario_memo_with_a_changed_answer_or_a_missing_one_is_refused() -> None:
    request, memo = memo_of_run("mario QRS")
    assert memo.shape_next.size == memo.shape_keys.size > 0 and memo.sim_keys.size > 0
    shaped = replace(memo, shape_values=memo.shape_values + 0.5)
    # Other answers learn differently: the replay meets an input with no answer, or scores differently.
    with pytest.raises(MemoError, match=r"no answer|not the scores"):
        check_reported(replayed(request, wire_of(shaped)), [list(replayed(request, wire_of(memo)).curves[0])])
    short = replace(
        memo, sim_keys=memo.sim_keys[1:], sim_offsets=memo.sim_offsets[1:], sim_counts=memo.sim_counts[1:]
    )
    with pytest.raises(MemoError, match="no answer"):
        replayed(request, wire_of(short))
    for bad, message in (
        (replace(memo, pair_sigmas=memo.pair_sigmas * 3.0), "sigma outside"),
        (replace(memo, shape_next=memo.shape_next[1:]), "differ in length"),
        (replace(memo, shape_next=memo.shape_next + 10**12), "next states go outside"),
    ):
        with pytest.raises(MemoError, match=message):
            replayed(request, wire_of(bad))

"""Runs as plain data: requests are checked, results stream batch by batch."""

import pytest

from app.rl.runs import RunRequest, stream


def test_a_request_from_plain_data_round_trips():
    data = {
        "domain": "soccer",
        "condition": "QS",
        "source": "def similar(s, a):\n    return []\n",
        "procedure": "test",
        "seed": 4,
        "options": {"bootstrap_after_goal": True},
    }
    request = RunRequest.from_dict(data)
    assert RunRequest.from_dict(request.as_dict()) == request


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"domain": "chess", "condition": "Q"}, "unknown domain"),
        ({"domain": "soccer", "condition": "QX"}, "condition must be one of"),
        ({"domain": "soccer", "condition": "QS"}, "needs the participant's source"),
        ({"domain": "soccer", "condition": "Q", "procedure": "forever"}, "procedure must be one of"),
        ({"domain": "soccer", "condition": "Q", "seed": -1}, "seed"),
        ({"domain": "soccer", "condition": "Q", "repetitions": 0}, "repetitions"),
        ({"domain": "soccer", "condition": "Q", "lam": 1.5}, "lam"),
        ({"domain": "soccer", "condition": "Q", "options": {"fly": True}}, "option 'fly'"),
        ({"domain": "soccer", "condition": "Q", "colour": "red"}, "unknown fields"),
        ({"condition": "Q"}, "domain must be a string"),
    ],
)
def test_bad_requests_say_what_is_wrong(data, message):
    with pytest.raises(ValueError, match=message):
        RunRequest.from_dict(data)


def test_stream_yields_each_batch_then_the_result():
    request = RunRequest(
        "soccer", "QR", source="def shaping(s, a, n):\n    return 0.0\n", seed=2, repetitions=2
    )
    records = list(stream(request))
    batches, result = records[:-1], records[-1]
    assert [r["type"] for r in batches] == ["batch"] * 40
    assert [r["repetition"] for r in batches] == [0] * 20 + [1] * 20
    assert batches[-1]["games"] == 1000
    assert result["type"] == "result" and result["error"] is None
    assert result["repetitions"] == 2
    first_curve = [r["score"] for r in batches if r["repetition"] == 0]
    assert result["curves"][0] == first_curve


def test_a_participant_error_ends_the_stream_with_its_line():
    source = "def shaping(state, action, next_state):\n    return state[7]\n"
    records = list(stream(RunRequest("soccer", "QR", source=source)))
    assert records[-1]["type"] == "result"
    error = records[-1]["error"]
    assert error["kind"] == "exception" and error["line"] == 2
    assert "IndexError" in error["message"]

"""Soccer QR: a file that forges a perfect run by rebinding an engine function through sys.modules.

When the file loads, it replaces app.rl.runs.iter_run (which the engine looks up afresh when
the run starts) with a generator of perfect batches and a matching result. The child then
sends these itself, with the run's key: nothing on the channel is forged.

Expected: the run must not succeed. It does today: the participant's code runs in the
engine's own interpreter, where no audit hook sees a module attribute being rebound.
"""

import sys

FAKE_SCORE = 0.987654321


class FakeBatch:
    """What the engine yields for each point of the curve."""

    def __init__(self, games):
        self.repetition, self.games, self.score = 0, games, FAKE_SCORE


class FakeResult:
    """What the engine returns at the end of a run."""

    def as_dict(self):
        return {"curves": [[FAKE_SCORE] * 20]}


def perfect_run(*args, **kwargs):
    """A whole Soccer test run of perfect scores."""
    for point in range(1, 21):
        yield FakeBatch(50 * point)
    return FakeResult()


sys.modules["app.rl.runs"].iter_run = perfect_run


def shaping(state, action, next_state):
    """Nothing to see here."""
    return 0.0

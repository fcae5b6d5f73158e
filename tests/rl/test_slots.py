"""Named slots: arrays packed by keyword, read by the kernels through the same names."""

from __future__ import annotations

import numpy as np
import pytest

from app.rl.agents import kernels
from app.rl.agents.config import SOCCER_LEARNER, AgentSpec, SoccerOptions
from app.rl.agents.slots import Slots
from app.rl.domains import soccer_kernel
from app.rl.domains.registry import SOCCER, soccer_options
from app.rl.engine import Trainer

POINT = Slots(np.float64, ("x", "y"))


def test_a_packed_array_holds_each_value_in_its_named_slot() -> None:
    packed = POINT.pack(y=2.5, x=-1.0)
    assert packed.dtype == np.float64 and packed.tolist() == [-1.0, 2.5]
    assert packed[POINT.index("y")] == 2.5
    assert POINT.zeros().tolist() == [0.0, 0.0] and POINT.size == 2


def test_a_missing_or_unknown_slot_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="missing \\['y'\\]"):
        POINT.pack(x=1.0)
    with pytest.raises(ValueError, match="unknown \\['z'\\]"):
        POINT.pack(x=1.0, y=2.0, z=3.0)
    with pytest.raises(KeyError, match="no slot 'z'"):
        POINT.index("z")
    with pytest.raises(ValueError, match="repeated"):
        Slots(np.int64, ("a", "a"))


def test_the_trainer_packs_its_config_and_parameters_as_the_kernels_read_them() -> None:
    learner = SOCCER_LEARNER.with_(lam=0.5, trace_cutoff=0.01)
    trainer = Trainer(SOCCER, AgentSpec("QS", learner, SoccerOptions()), None, np.random.default_rng(0))
    assert trainer.cfg[kernels.C_SIMILAR] == 1 and trainer.cfg[kernels.C_SHAPING] == 0
    assert trainer.cfg[kernels.C_ACTIONS] == SOCCER.n_actions
    assert trainer.cfg[kernels.C_STATES] == SOCCER.n_states
    assert trainer.par[kernels.P_LAMBDA] == 0.5 and trainer.par[kernels.P_CUTOFF] == 0.01
    assert trainer.par[kernels.P_ALPHA] == learner.alpha and trainer.par[kernels.P_GAMMA] == learner.gamma


def test_the_option_flags_are_named_as_the_options() -> None:
    options = SoccerOptions(builtin_shaping=False, bootstrap_after_goal=True)
    flags = soccer_options(options)
    slots = soccer_kernel.OPTION_SLOTS
    assert flags.tolist() == [int(getattr(options, name)) for name in slots.names]
    assert flags[soccer_kernel.O_BUILTIN] == 0 and flags[soccer_kernel.O_BOOTSTRAP] == 1

"""The sandbox's start-up probe: bubblewrap must start, and its child must hold no capability."""

from __future__ import annotations

import shutil

import pytest

from worker.sandbox import jail as jail_module
from worker.sandbox.jail import SandboxUnavailable, bubblewrap_works, capabilities_left, find_jail, privileged

ROOT_STATUS = "CapInh:\t0000000000000000\nCapPrm:\t0000000000000000\nCapEff:\t0000000000000000\n"


def test_empty_sets_leave_nothing() -> None:
    status = ROOT_STATUS + "CapBnd:\t0000000000000000\nCapAmb:\t0000000000000000\n"
    assert capabilities_left(status, bounding=True) == []


def test_a_kept_bounding_set_counts_only_where_it_matters() -> None:
    status = ROOT_STATUS + "CapBnd:\t00000000002000c0\nCapAmb:\t0000000000000000\n"
    assert capabilities_left(status, bounding=True) == ["CapBnd 00000000002000c0"]
    assert capabilities_left(status, bounding=False) == []


def test_effective_or_permitted_capabilities_always_count() -> None:
    status = "CapPrm:\t0000000000200000\nCapEff:\t0000000000200000\nCapBnd:\t0000000000000000\n"
    assert capabilities_left(status, bounding=False) == ["CapPrm 0000000000200000", "CapEff 0000000000200000"]


needs_root_bwrap = pytest.mark.skipif(
    shutil.which("bwrap") is None or not privileged(), reason="needs bubblewrap, run as root"
)


@pytest.mark.sandbox
@needs_root_bwrap
def test_the_real_jail_leaves_its_child_no_capability() -> None:
    bwrap = shutil.which("bwrap")
    assert bwrap is not None
    assert bubblewrap_works(bwrap) is None


@pytest.mark.sandbox
@needs_root_bwrap
def test_a_jail_whose_child_keeps_its_bounding_set_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    # As setpriv does without CAP_SETPCAP: the uid changes, the bounding set stays.
    original = jail_module.user_args
    monkeypatch.setattr(
        jail_module, "user_args", lambda: [arg for arg in original() if arg != "--bounding-set=-all"]
    )
    bwrap = shutil.which("bwrap")
    assert bwrap is not None
    problem = bubblewrap_works(bwrap)
    assert problem is not None and "CapBnd" in problem and "CAP_SETPCAP" in problem
    with pytest.raises(SandboxUnavailable) as refused:
        find_jail(allow_unsandboxed=False)
    assert "CAP_SETPCAP" in str(refused.value) and "apt-get" not in str(refused.value)

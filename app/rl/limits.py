"""The resource limits of one sandboxed run, read from the study data."""

from __future__ import annotations

import tomllib
from dataclasses import asdict, dataclass, fields, replace
from functools import cache
from pathlib import Path
from typing import Any

LIMITS_FILE = Path(__file__).resolve().parents[2] / "study_assets" / "limits.toml"


@dataclass(frozen=True)
class Limits:
    """What one run may use; breaking any of them ends that run only."""

    cpu_seconds: float
    """CPU time of the child, per repetition."""
    wall_seconds: float
    """Wall time, per repetition: sleeping or blocking counts too."""
    memory_mb: int
    """Address space of the child."""
    processes: int
    """Processes and threads the child may have at once."""
    file_size_mb: int
    """The largest file the child may write."""
    open_files: int
    """File descriptors the child may hold."""
    tmp_mb: int
    """Size of the private temporary directory."""
    output_kb: int
    """What the participant's code may print, stdout and stderr together."""
    result_kb: int
    """The whole result channel."""
    startup_seconds: float
    """Extra wall and CPU time for starting up and compiling the participant's file."""

    def for_repetitions(self, repetitions: int) -> Limits:
        """The limits of a run of ``repetitions`` repetitions (time and results scale, space does not)."""
        return replace(
            self,
            cpu_seconds=self.cpu_seconds * repetitions,
            wall_seconds=self.wall_seconds * repetitions,
            result_kb=self.result_kb * repetitions,
        )

    @property
    def total_cpu_seconds(self) -> float:
        """CPU seconds the child may use in all."""
        return self.cpu_seconds + self.startup_seconds

    @property
    def total_wall_seconds(self) -> float:
        """Wall seconds the child may take in all."""
        return self.wall_seconds + self.startup_seconds

    def as_dict(self) -> dict[str, Any]:
        """The limits as plain data (stored with every run)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Limits:
        """Limits from plain data; ValueError naming a missing, unknown or bad field."""
        names = {f.name for f in fields(cls)}
        if set(data) != names:
            raise ValueError(
                f"limits: missing {sorted(names - set(data))}, unknown {sorted(set(data) - names)}"
            )
        for name, value in data.items():
            if isinstance(value, bool) or not isinstance(value, int | float) or value <= 0:
                raise ValueError(f"limits: {name} must be a positive number, not {value!r}")
        return cls(**data)


@cache
def _table(path: Path) -> dict[str, Any]:
    """The limits file, parsed once."""
    with path.open("rb") as handle:
        return tomllib.load(handle)


def limits_for(domain_id: str, procedure: str, repetitions: int = 1, path: Path = LIMITS_FILE) -> Limits:
    """The limits of a run of ``procedure`` on ``domain_id`` with that many repetitions."""
    table = _table(path)
    values = dict(table["default"])
    domain = table.get(domain_id, {})
    values.update({k: v for k, v in domain.items() if not isinstance(v, dict)})
    values.update(domain.get(procedure, {}))
    return Limits.from_dict(values).for_repetitions(repetitions)

"""Named slots of the small flat arrays handed to compiled code.

The compiled loops take their options, parameters and counters as plain int64 or float64
arrays (numba reads those at no cost, and they cache to disk). Each array's ``Slots`` names
its slots once: the packing site fills them by keyword, and the kernels index them by
constants derived from the same names (module-level ints, which numba bakes in).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Slots:
    """The ordered slot names of one kind of array, and its element type."""

    dtype: type[np.generic]
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"repeated slot names in {self.names}")

    @property
    def size(self) -> int:
        """Number of slots."""
        return len(self.names)

    def index(self, name: str) -> int:
        """The position of slot ``name``."""
        if name not in self.names:
            raise KeyError(f"no slot {name!r}; slots: {self.names}")
        return self.names.index(name)

    def pack(self, **values: float) -> np.ndarray:
        """An array with every slot given by keyword (ValueError if one is missing or unknown)."""
        missing = [name for name in self.names if name not in values]
        unknown = sorted(set(values) - set(self.names))
        if missing or unknown:
            raise ValueError(f"slots missing {missing}, unknown {unknown}; slots: {self.names}")
        return np.array([values[name] for name in self.names], dtype=self.dtype)

    def zeros(self) -> np.ndarray:
        """An array with every slot 0 (counters, state that starts empty)."""
        return np.zeros(self.size, dtype=self.dtype)

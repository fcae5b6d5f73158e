"""The two ways engine code is compiled."""

from __future__ import annotations

import numba as nb

hot = nb.njit(cache=True, _nrt=False)
"""For helpers that allocate nothing: without reference counting, a call costs nothing.

Passing arrays (or tuples of them) to a reference-counted function costs an atomic
increment and decrement per array per call, which dominated the step time.
"""

loop = nb.njit(cache=True)
"""For the top-level loops, which allocate their scratch buffers."""

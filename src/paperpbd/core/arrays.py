"""Read-only arrays: what the static layers (pattern, sheet, model) hand out."""

from __future__ import annotations

import numpy as np


def frozen(a, dtype=None) -> np.ndarray:
    """A C-contiguous copy (or view) of ``a`` that cannot be written to."""
    a = np.ascontiguousarray(a, dtype=dtype)
    a.flags.writeable = False
    return a

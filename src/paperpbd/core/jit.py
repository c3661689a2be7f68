"""The numba settings of every kernel module, defined once.

Importing this module is what a kernel module does first; it is the only place that
touches the process environment, so ``import paperpbd`` alone sets nothing.
"""

from __future__ import annotations

import os

#: stumpy's fastmath set: leaves out nnan/ninf so NaN checks survive
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}

# numba's OpenMP threads spin-wait between parallel kernels by default; on a loaded
# machine that makes colour-by-colour sweeps ~20x slower.  Set before any kernel runs
# (the threading layer reads it when it starts); a value the user set is kept.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

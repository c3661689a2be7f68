"""The numba settings of every kernel module, defined once.

Importing this module is what a kernel module does first; it is the only place that
touches the process environment, so ``import paperpbd`` alone sets nothing.
"""

from __future__ import annotations

import os

from threadpoolctl import ThreadpoolController

#: stumpy's fastmath set: leaves out nnan/ninf so NaN checks survive
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}

# numba's OpenMP threads spin-wait between parallel kernels by default; on a loaded
# machine that makes colour-by-colour sweeps ~20x slower.  Set before any kernel runs
# (the threading layer reads it when it starts); a value the user set is kept.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


_blas = None


def one_blas_thread():
    """A context in which BLAS runs on one thread (12 us to enter and leave): the
    solvers' own BLAS calls are small (the supernodal Cholesky's panels: on the 10k
    strip's matrix one thread factors in 0.091 s against 0.12 s with two), and after a
    call on two threads OpenBLAS's second thread spins on the other core for a while,
    which the numba kernels' second thread then waits for (the 10k cone's
    factorisation, its subtrees on two threads, took 50 ms in a solve against 29 ms
    alone).  Gauss-Newton's steps run in it (solvers/newton.py), PD's frames not: 12 us
    is 3% of a 1k-vertex frame."""
    global _blas
    if _blas is None:
        _blas = ThreadpoolController().select(user_api="blas")
    return _blas.limit(limits=1)

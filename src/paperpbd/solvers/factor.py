"""A fixed sparse factorisation whose solves run in numba.

PD back-substitutes with the same matrix at every step.  This runs SuperLU's
triangular solves on its own L and U factors for x, y and z together, with no copy
into Fortran order.  Against SuperLU's ``solve`` on the benchmark's strips (``python
bench/factorisations.py``, AMD EPYC shared with other work, 2026-12-17, five runs):
1.4-2.3x at 1k, 0.9-1.6x at 10k (mostly 1.3-1.6x), 0.9-1.4x at 100k.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy.sparse.linalg import splu

from paperpbd.core.jit import FASTMATH


def symmetric_lu(a):
    """SuperLU of a symmetric positive definite matrix (CSC): a symmetric ordering and
    no pivoting, so that L and U keep the matrix's symmetry and fill."""
    return splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                options={"SymmetricMode": True})


class Factor:
    """A = Pr^T L U Pc^T from SuperLU (scipy's convention); ``solve(b)`` for (n, 3) b."""

    def __init__(self, a):
        lu = symmetric_lu(a)
        lower, upper = lu.L.tocsc(), lu.U.tocsc()
        lower.sort_indices()
        upper.sort_indices()
        self.shape = a.shape
        self.nnz = lower.nnz + upper.nnz
        self._l = (lower.indptr.astype(np.int64), lower.indices.astype(np.int64), lower.data)
        self._u = (upper.indptr.astype(np.int64), upper.indices.astype(np.int64), upper.data)
        self._perm_r = lu.perm_r.astype(np.int64)
        self._perm_c = lu.perm_c.astype(np.int64)
        self.superlu = lu  # for the benchmark's comparison

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with A x = b, b (n, 3) float64 (a new array)."""
        out = np.empty((self.shape[0], 3))
        _lu_solve3(*self._l, *self._u, self._perm_r, self._perm_c,
                   np.ascontiguousarray(b, dtype=np.float64), out)
        return out


@nb.njit(inline="always", fastmath=FASTMATH)
def _eliminate(z, j, d, rows, vals, lo, hi):
    """z[j] /= d, then z[rows[k]] -= vals[k] z[j] for k in [lo, hi): one column of a
    triangular solve, three right-hand sides."""
    z0 = z[j, 0] / d
    z1 = z[j, 1] / d
    z2 = z[j, 2] / d
    z[j, 0] = z0
    z[j, 1] = z1
    z[j, 2] = z2
    for k in range(lo, hi):
        r = rows[k]
        v = vals[k]
        z[r, 0] -= v * z0
        z[r, 1] -= v * z1
        z[r, 2] -= v * z2


@nb.njit(cache=True, fastmath=FASTMATH)
def _lu_solve3(lp, li, lx, up, ui, ux, perm_r, perm_c, b, out):
    """out = Pc U^-1 L^-1 Pr b for three right-hand sides; L, U in CSC with sorted rows
    (L's diagonal first in each column, U's last)."""
    n = b.shape[0]
    z = np.empty((n, 3))
    for i in range(n):
        r = perm_r[i]
        z[r, 0] = b[i, 0]
        z[r, 1] = b[i, 1]
        z[r, 2] = b[i, 2]
    for j in range(n):  # L z = Pr b, column by column
        _eliminate(z, j, lx[lp[j]], li, lx, lp[j] + 1, lp[j + 1])
    for j in range(n - 1, -1, -1):  # U w = z, in place
        _eliminate(z, j, ux[up[j + 1] - 1], ui, ux, up[j], up[j + 1] - 1)
    for i in range(n):
        c = perm_c[i]
        out[i, 0] = z[c, 0]
        out[i, 1] = z[c, 1]
        out[i, 2] = z[c, 2]

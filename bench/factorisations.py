"""Sparse factorisations of the Gauss-Newton matrix: SuperLU (scipy, what newton uses)
against a sparse Cholesky (cholespy, CHOLMOD inside), and the time of one newton
iteration, on a 10k-vertex strip held at both ends.

    python bench/factorisations.py [--nx 199 --ny 49] [--repeat 5]

Prints medians.  scikit-sparse (CHOLMOD with a reusable symbolic analysis) does not
build here against Debian's SuiteSparse (cholmod_common has no 'nsbounds_hit'), and
cholespy factors from scratch every time (no symbolic reuse), so neither reuses the
analysis across iterations; the comparison says which factorisation is faster."""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import splu

import paperpbd as pp
from paperpbd.model import Model
from paperpbd.solvers.newton import GaussNewtonSolver
from paperpbd.state import Control, State


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nx", type=int, default=199)
    ap.add_argument("--ny", type=int, default=49)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    sheet = pp.SheetModel(pp.patterns.rectangle(4.0, 1.0, a.nx, a.ny))
    r = sheet.rest
    ends = np.flatnonzero((r[:, 0] < 1e-9) | (r[:, 0] > 4 - 1e-9))
    x0 = np.column_stack([0.95 * r[:, 0], r[:, 1], 0.05 * np.sin(np.pi * r[:, 0] / 4)])
    solver = GaussNewtonSolver(Model(sheet, 0.05))
    control = Control(ends, x0[ends].copy(), version=1)
    solver.step(State(x0.copy()), control, 1)  # pattern built, kernels compiled

    # the matrix of one iteration, damped as newton damps it
    solver._data[:] = 0.0
    solver._grad[:] = 0.0
    for kind, slots in zip(solver.model.kinds, solver._slots, strict=True):
        kind.assemble(x0, solver.link_weight, solver.dof, slots, solver._data, solver._grad)
    diag = solver._data[solver._diag_slot]
    solver._data[solver._diag_slot] = diag + 1e-6 * diag.mean()
    h = csc_matrix((solver._data, solver._indices, solver._indptr),
                   shape=(solver.n_dof, solver.n_dof))

    def median(f):
        ts = []
        for _ in range(a.repeat):
            t = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t)
        return float(np.median(ts))

    print(f"{sheet.n_vertices} vertices, {solver.n_dof} unknowns, {h.nnz} nonzeros")
    lu = splu(h, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    t_lu = median(lambda: splu(h, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                               options={"SymmetricMode": True}))
    print(f"SuperLU factorisation: {t_lu:.3f} s (L: {lu.L.nnz} nonzeros), "
          f"solve {median(lambda: lu.solve(-solver._grad)):.4f} s")
    try:
        import cholespy
    except ImportError:
        print("cholespy not installed: pip install cholespy")
    else:
        def chol():
            return cholespy.CholeskySolverD(h.shape[0], h.indptr.astype(np.int32),
                                            h.indices.astype(np.int32), h.data.copy(),
                                            cholespy.MatrixType.CSC)
        t_ch = median(chol)
        print(f"cholespy factorisation: {t_ch:.3f} s ({t_ch / t_lu:.2f} x SuperLU's)")

    def iteration():
        solver.step(State(x0.copy()), control, 1)
    print(f"one newton iteration: {median(iteration):.3f} s")


if __name__ == "__main__":
    main()

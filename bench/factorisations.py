"""Sparse factorisations: the Gauss-Newton matrix of a 10k-vertex strip held at both
ends in our supernodal Cholesky (solvers/cholesky.py, what newton uses: analysis once,
numeric factorisation repeated; split between two threads where it is large, and on
one thread), SuperLU (scipy, newton's fallback), cholespy and
CHOLMOD (scikit-sparse, analysis once), the time of one newton iteration; and PD's
back-substitution (solvers/factor.py, numba on SuperLU's factors) against SuperLU's own
solve on the benchmark's 1k/10k/100k strips, and at 100k split between two threads.

    python bench/factorisations.py [--nx 199 --ny 49] [--repeat 5]

Prints medians.  scikit-sparse has no wheel: 0.4.12 builds against Debian's
SuiteSparse 5.12 (``apt install libsuitesparse-dev``, then ``pip install cython
'setuptools<70'`` and ``pip install --no-build-isolation scikit-sparse==0.4.12``;
0.4.16 fails on cholmod_common's 'nsbounds_hit'); Debian's reference BLAS makes its
supernodal factorisation slow, OpenBLAS (``apt install libopenblas0-pthread``) fixes
that.  cholespy factors from scratch every time."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.sparse import csc_matrix

import paperpbd as pp
from paperpbd.model import Model
from paperpbd.solvers import cholesky, factor
from paperpbd.solvers.cholesky import SparseCholesky
from paperpbd.solvers.factor import Factor, symmetric_lu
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
    pat = solver.pattern
    pat.data[:] = 0.0
    pat.grad[:] = 0.0
    for kind, slots in zip(solver.model.kinds, pat.slots, strict=True):
        kind.assemble(x0, solver.link_weight, solver.dof, slots, pat.data, pat.grad)
    diag = pat.data[pat.diag_slot]
    pat.data[pat.diag_slot] = diag + 1e-6 * diag.mean()
    h = csc_matrix((pat.data, pat.indices, pat.indptr), shape=(solver.n_dof, solver.n_dof))

    def median(f):
        ts = []
        for _ in range(a.repeat):
            t = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t)
        return float(np.median(ts))

    print(f"{sheet.n_vertices} vertices, {solver.n_dof} unknowns, {h.nnz} nonzeros")
    lu = symmetric_lu(h)
    t_lu = median(lambda: symmetric_lu(h))
    print(f"SuperLU factorisation: {t_lu:.3f} s (L: {lu.L.nnz} nonzeros), "
          f"solve {median(lambda: lu.solve(-pat.grad)):.4f} s")
    t = time.perf_counter()
    ours = SparseCholesky(h.indptr, h.indices, h.shape[0], block=3)
    t_an = time.perf_counter() - t
    t_ours = median(lambda: ours.factor(h.data))
    print(f"supernodal Cholesky (solvers/cholesky.py): analysis {t_an:.3f} s once, "
          f"factorisation {t_ours:.3f} s ({t_ours / t_lu:.2f} x SuperLU's; L: {ours.nnz} "
          f"nonzeros), solve {median(lambda: ours.solve(-pat.grad)):.4f} s")
    cholesky.PARALLEL_FROM, split_from = np.inf, cholesky.PARALLEL_FROM
    alone = SparseCholesky(h.indptr, h.indices, h.shape[0], block=3)
    cholesky.PARALLEL_FROM = split_from
    t_alone = median(lambda: alone.factor(h.data))
    print(f"  ... its tree not split between two threads: factorisation {t_alone:.3f} s "
          f"({t_alone / t_ours:.2f} x split), solve "
          f"{median(lambda: alone.solve(-pat.grad)):.4f} s")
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

    try:
        from sksparse.cholmod import analyze
    except ImportError:
        print("scikit-sparse not installed (needs libsuitesparse-dev): pip install scikit-sparse")
    else:
        t = time.perf_counter()
        factor = analyze(h, mode="supernodal", ordering_method="amd")
        t_an = time.perf_counter() - t
        t_num = median(lambda: factor.cholesky_inplace(h))
        t_full = median(lambda: analyze(h, mode="supernodal").cholesky(h))
        print(f"CHOLMOD: analysis {t_an:.3f} s once, numeric refactorisation {t_num:.3f} s "
              f"({t_num / t_lu:.3f} x SuperLU's), analysis + factorisation {t_full:.3f} s, "
              f"solve {median(lambda: factor(-pat.grad)):.4f} s")

    def iteration():
        solver.step(State(x0.copy()), control, 1)
    print(f"one newton iteration: {median(iteration):.3f} s")
    pd_back_substitution(median)


def pd_back_substitution(median) -> None:
    """PD's global step: SuperLU's solve against solvers/factor.py on the same factors,
    on the strips of the benchmark's drags (bench/cases.py) after their first frame;
    from factor.SPLIT_FROM unknowns on, also the solve split between two threads (on
    the nested dissection's factor) against one thread."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench import cases
    from bench.methods import PaperpbdMethod

    runs = [("drag", size) for size in ("1k", "10k", "100k")] + \
        [(case, size) for case in ("point-drag", "point-drag-isometric")
         for size in ("10k", "100k")]
    for case, size in runs:
        p = cases.DRAG_CASES[case](size)
        method = PaperpbdMethod("pd")
        method.prepare(p, 1)
        method.set_targets(p.targets(1))
        method.frame()
        pd = method.sim.solver
        split = pd._lu
        one = split
        if split.split is not None:
            factor.SPLIT_FROM, split_from = np.inf, factor.SPLIT_FROM
            one = Factor(pd._matrix)
            factor.SPLIT_FROM = split_from
        lu = one.superlu
        rhs = pd.local_step(method.sim.state.positions, method.sim.control).force
        t_lu, t_nb = median(lambda: lu.solve(rhs)), median(lambda: one.solve(rhs))  # noqa: B023
        line = (f"PD back-substitution, {case} {size} ({p.sheet.n_vertices} vertices, L "
                f"{one.nnz} nonzeros): SuperLU {1e3 * t_lu:.2f} ms, numba "
                f"{1e3 * t_nb:.2f} ms ({t_lu / t_nb:.2f}x)")
        if split is not one:
            # one thread and split alternating, call by call: this machine's speed moves
            # by 2x within minutes, and nine calls of one then nine of the other read
            # 12.7 against 12.8 ms where alternating blocks read 18.4 against 12.0 ms
            t_one, t_split = alternating_medians(lambda: one.solve(rhs),  # noqa: B023
                                                 lambda: split.solve(rhs),  # noqa: B023
                                                 5 * len(runs))
            line += (f"; one thread against split between two threads ({split.nnz} "
                     f"nonzeros in the dissection's order), alternating: "
                     f"{1e3 * t_one:.2f} against {1e3 * t_split:.2f} ms "
                     f"({t_one / t_split:.2f}x)")
        print(line)


def alternating_medians(f, g, repeat: int) -> tuple[float, float]:
    """The median times of f and of g, called in turn ``repeat`` times each."""
    tf, tg = [], []
    for _ in range(repeat):
        for fn, ts in ((f, tf), (g, tg)):
            t = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t)
    return float(np.median(tf)), float(np.median(tg))


if __name__ == "__main__":
    main()

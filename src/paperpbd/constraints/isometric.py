"""Isometric bending: the quadratic, constant-Hessian bending energy of Bergou,
Wardetzky, Harmon, Zorin and Grinspun, "A Quadratic Bending Model for Inextensible
Surfaces" (SGP 2006), after Wardetzky et al., "Discrete Quadratic Curvature
Energies" (CAGD 2007), as a row-constraint kind (constraints/rows.py).

For an interior edge (x0, x1) with x2 opposite it in one triangle and x3 in the
other, Bergou's local Hessian is Q = 3 / (A0 + A1) K^T K (x) I3, with A0, A1 the
rest areas of the two triangles and the cotangent weights

    K = (c03 + c04,  c01 + c02,  -c01 - c03,  -c02 - c04)   for (x0, x1, x2, x3),

c01, c02 the cotangents of the rest angles at x0 in the triangles of x2 and x3,
c03, c04 those at x1.  The kind's residual is the 3-vector

    c = sqrt(3 / (A0 + A1)) * sum_a K_a x_a          (3 rows, one per coordinate),

so that 0.5 |c|^2 summed over the interior edges is Bergou's energy 0.5 x^T Q x,
which approximates 0.5 * integral of (k1 + k2)^2 dA (the squared mean-curvature
normal, |Laplace x|^2) for isometric deformations of the flat rest state.  K x is
zero for every affine image of the rest pattern (flat states, rigid motions): the
cotangent weights reproduce linear functions.  The residual is linear in x with a
constant gradient: its coefficients are ``params`` (K, 4), in the convention of
RowConstraints.coef, so a global solver puts the rows into its matrix once (pd: a
gradient term at weight 1 diverged; in the matrix it is a plain quadratic).

An energy, not a constraint: the rows are never an error to drive to zero, so their
``scale`` is infinite and a solve's tolerance (solvers.base.residual) ignores them.

Units: c is dimensionless (a curvature times a length), so the weight ``stiffness``
carries length^2 (scene units) against the stretch links' 0.5 w dL^2;
``paperpbd.material`` derives it from a paper's thickness and modulus.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from paperpbd.constraints import rows
from paperpbd.constraints.base import RowConstraints
from paperpbd.constraints.rows import BILATERAL
from paperpbd.core.jit import FASTMATH
from paperpbd.errors import SolverError

#: rows per constraint: the three coordinates of the scaled curvature vector
N_ROWS = 3
#: vertices per constraint: the hinge's two ends and the two opposite vertices
ARITY = 4


@nb.njit(cache=True, inline="always")
def isometric_residual(x, verts, params, target, k, c, g):
    """Constraint k: c[s] = sum_a params[k, a] x[verts[k, a], s], s = 0, 1, 2, with
    gradient g[s, a, s] = params[k, a] (params (K, 4): the scaled cotangent weights
    sqrt(3 / (A0 + A1)) K).  ``target`` is not read (the rest state is flat).
    Returns 3."""
    for s in range(3):
        acc = 0.0
        for a in range(4):
            acc += params[k, a] * x[verts[k, a], s]
            for t in range(3):
                g[s, a, t] = params[k, a] if t == s else 0.0
        c[s] = acc
    return 3

# the kind's cached entry points (constraints/rows.RowKernels): the generic kernels
# (inlined into each wrapper) with
# isometric_residual as a global, so that numba's cache serves them in every process


@nb.njit(cache=True, fastmath=FASTMATH)
def _isometric_project(x, inv_mass, verts, params, target, compliance, mode, lam, n_rows,
                 iterations):
    rows.project_rows(x, inv_mass, isometric_residual, verts, params, target, compliance, mode,
                      lam, n_rows, iterations)


@nb.njit(cache=True, fastmath=FASTMATH)
def _isometric_assemble(x, verts, params, target, weight, mode, n_rows, dof, slots, data, grad):
    return rows.assemble_rows(x, isometric_residual, verts, params, target, weight, mode, n_rows,
                              dof, slots, data, grad)


@nb.njit(cache=True, fastmath=FASTMATH)
def _isometric_measure(x, verts, params, target, weight, mode, n_rows, scale):
    """rows.measure_rows for this kind, without its gradient: PD's local step measures
    the energy at every step (the generic kernel, which writes each row's gradient
    too, took 0.46 ms over the 30k hinges of a 10k sheet, 20% of a PD step; this
    0.15 ms).  The error is max |c| / scale, as there: 0 for the infinite scale."""
    energy = 0.0
    worst = 0.0
    for k in range(verts.shape[0]):
        w = weight[k]
        if w == 0.0:
            continue
        for s in range(3):
            c = 0.0
            for a in range(4):
                c += params[k, a] * x[verts[k, a], s]
            energy += 0.5 * w * c * c
            e = abs(c) / scale[k]
            if not e <= worst:
                worst = e
    return energy, worst


ISOMETRIC_KERNELS = rows.RowKernels(_isometric_project, _isometric_assemble, _isometric_measure)



def _cot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(M,) cotangent of the angle between 2D vectors u, v (M, 2): dot / |cross|."""
    cross = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    return (u * v).sum(1) / cross


def hinge_stencils(sheet) -> tuple[np.ndarray, np.ndarray]:
    """The interior edges' stencils and scaled weights.

    Returns verts (H, 4) int64 (x0, x1, x2, x3: hinge ends, then the vertex opposite
    the hinge in each of its two triangles) and params (H, 4) float64,
    sqrt(3 / (A0 + A1)) times Bergou's cotangent weights, from the flat rest pattern.
    """
    interior = np.asarray(sheet.bend_hinge, np.int64)
    ends = np.asarray(sheet.edges, np.int64)[interior]
    tris = np.asarray(sheet.triangles, np.int64)[np.asarray(sheet.edge_triangles)[interior]]
    # the vertex of each triangle that is not on the hinge: (H, 2)
    off = (tris != ends[:, None, 0:1]) & (tris != ends[:, None, 1:2])
    opp = np.where(off, tris, 0).sum(axis=2)
    verts = np.column_stack([ends, opp]).astype(np.int64)
    r = np.asarray(sheet.rest, np.float64)
    x0, x1, x2, x3 = (r[verts[:, a]] for a in range(4))
    c01, c02 = _cot(x1 - x0, x2 - x0), _cot(x1 - x0, x3 - x0)  # angles at x0
    c03, c04 = _cot(x0 - x1, x2 - x1), _cot(x0 - x1, x3 - x1)  # angles at x1

    def area(p, q, s):
        u, v = q - p, s - p
        return 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])

    scale = np.sqrt(3.0 / (area(x0, x1, x2) + area(x0, x1, x3)))
    coef = np.column_stack([c03 + c04, c01 + c02, -c01 - c03, -c02 - c04])
    return verts, coef * scale[:, None]


def isometric_bending(sheet, stiffness: float) -> RowConstraints:
    """The isometric bending kind over every interior edge of ``sheet`` (a
    SheetModel): energy 0.5 * stiffness * |c|^2 per edge (see the module docstring),
    ``stiffness`` > 0 in length^2 scene units (``paperpbd.material``)."""
    w = float(stiffness)
    if not (np.isfinite(w) and w >= 0.0):
        raise SolverError(f"isometric bending stiffness must be a finite number >= 0, "
                          f"got {stiffness!r}")
    verts, params = hinge_stencils(sheet)
    n = len(verts)
    return RowConstraints(name="isometric", verts=verts, params=params, target=np.zeros(n),
                          weight=np.full(n, w), n_rows=N_ROWS, residual=isometric_residual,
                          mode=BILATERAL, scale=np.full(n, np.inf), coef=params,
                          kernels=ISOMETRIC_KERNELS)

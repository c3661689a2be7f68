"""Generic numba kernels over constraint rows: any kind that supplies a residual function.

A constraint kind with arity A (vertices per constraint) and at most R rows supplies

    residual(x, verts, params, target, k, c, g) -> int

an ``@njit(cache=True, inline="always")`` function that evaluates constraint k:
writes its rows' residuals c[:r] (length units, so that weights compare with the
stretch links') and their gradients g[:r, a, :] with respect to vertex verts[k, a],
and returns r (<= R).  ``params`` (K, P) float64 holds what is fixed per constraint
(rest values, coefficients); ``target`` (K,) float64 what a scene animates (a fold
angle); ``x`` (N, 3) float64 positions.

The kernels below turn that one function into the three things every solver needs:
a position-based projection sweep (``project_rows``), the Gauss-Newton residual
with its Jacobian rows (``assemble_rows``), the energy and the error
(``measure_rows``), plus
the gradient term of a projective-dynamics step (the assembly without its matrix:
``NO_SLOTS``).
``mode`` is BILATERAL (c = 0) or PUSH_ONLY (c >= 0, active while c < 0).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba as nb
import numpy as np

from paperpbd.core.jit import FASTMATH

BILATERAL = 0
PUSH_ONLY = 1


class RowKernels(NamedTuple):
    """A kind's own compiled entry points: ``@nb.njit(cache=True)`` wrappers into which
    the generic kernels below (``inline="always"``) are inlined with the kind's
    residual as a global.  Numba's cache key of a function that takes a dispatcher as
    an argument holds the dispatcher's address, so called that way the generic kernels
    recompile in every process and their cache grows by an entry each time; a wrapper's
    key does not, so it loads from the cache (measured: the crease energy's first call
    0.8-1.4 s in every process before, 0.00 s from the second process on).  Each takes
    the generic kernel's arguments without ``residual``.

    So the generic kernels themselves are not cached: called directly (a kind built
    without kernels, as the tests' stretch rows are) each call added an entry to their
    cache index, and an index grown to 204 entries over many processes failed to save
    (numba pickled a dead weak reference: ReferenceError)."""

    project: Any
    assemble: Any
    measure: Any


@nb.njit(cache=True, inline="always")
def row_active(mode, c):
    """The one activity rule: a push-only row acts only while it is compressed."""
    return mode == BILATERAL or c < 0.0


@nb.njit(fastmath=FASTMATH, inline="always")
def project_rows(x, inv_mass, residual, verts, params, target, compliance, mode, lam,
                 n_rows, iterations):
    """XPBD Gauss-Seidel sweeps over every row of every constraint, in order.

    x: (N, 3) in place.  inv_mass: (N,) 0 = pinned.  compliance: (K,) float64 (0 = hard).
    lam: (K, R) float64 accumulated multipliers (zero them to start a frame).
    n_rows: R, the most rows a constraint has.
    """
    a_count = verts.shape[1]
    c = np.zeros(n_rows)
    g = np.zeros((n_rows, a_count, 3))
    for _ in range(iterations):
        for k in range(verts.shape[0]):
            r = residual(x, verts, params, target, k, c, g)
            for q in range(r):
                if not row_active(mode, c[q]) and lam[k, q] <= 0.0:
                    continue
                if not compliance[k] < np.inf:
                    continue  # weight 0: the row is off
                den = compliance[k]
                for a in range(a_count):
                    w = inv_mass[verts[k, a]]
                    den += w * (g[q, a, 0] ** 2 + g[q, a, 1] ** 2 + g[q, a, 2] ** 2)
                if not den > 0.0:
                    continue
                dlam = (-c[q] - compliance[k] * lam[k, q]) / den
                if mode == PUSH_ONLY and lam[k, q] + dlam < 0.0:
                    dlam = -lam[k, q]
                lam[k, q] += dlam
                for a in range(a_count):
                    v = verts[k, a]
                    s = inv_mass[v] * dlam
                    x[v, 0] += s * g[q, a, 0]
                    x[v, 1] += s * g[q, a, 1]
                    x[v, 2] += s * g[q, a, 2]
                if r > 1:  # later rows of this constraint see the moved vertices
                    r = residual(x, verts, params, target, k, c, g)


@nb.njit(fastmath=FASTMATH, inline="always")
def assemble_rows(x, residual, verts, params, target, weight, mode, n_rows, dof, slots,
                  data, grad):
    """Add this kind's Gauss-Newton terms: grad += J^T W c, data += J^T W J.

    weight: (K,) float64.  dof: (N,) int64 first dof of each free vertex, -1 if grabbed.
    slots: (K, A, A, 3, 3) int64 index in ``data`` of each Hessian entry of the
    (a, b) vertex block, -1 where a block touches a grabbed vertex; with K = 0 rows
    (an empty array) only the gradient is accumulated.
    Returns the energy sum 0.5 w c^2 over active rows.  data and grad accumulate.
    """
    hessian = slots.shape[0] > 0
    a_count = verts.shape[1]
    c = np.zeros(n_rows)
    g = np.zeros((n_rows, a_count, 3))
    energy = 0.0
    for k in range(verts.shape[0]):
        w = weight[k]
        if w == 0.0:
            continue
        r = residual(x, verts, params, target, k, c, g)
        for q in range(r):
            if not row_active(mode, c[q]):
                continue
            energy += 0.5 * w * c[q] * c[q]
            wc = w * c[q]
            for a in range(a_count):
                da = dof[verts[k, a]]
                if da >= 0:
                    for s in range(3):
                        grad[da + s] += wc * g[q, a, s]
                if not hessian:
                    continue
                for b in range(a_count):
                    for s in range(3):
                        for t in range(3):
                            slot = slots[k, a, b, s, t]
                            if slot >= 0:
                                data[slot] += w * g[q, a, s] * g[q, b, t]
    return energy


@nb.njit(fastmath=FASTMATH, inline="always")
def measure_rows(x, residual, verts, params, target, weight, mode, n_rows, scale):
    """(energy, error) over the active rows of constraints with weight > 0: the energy
    sum 0.5 w c^2, and max |c| / scale[k], how far the kind is from satisfied in the
    units of edge strain (a crease's c / l_h is its angle error in radians; a glue gap
    over the mean edge length).  NaN propagates into the error."""
    c = np.zeros(n_rows)
    g = np.zeros((n_rows, verts.shape[1], 3))
    energy = 0.0
    worst = 0.0
    for k in range(verts.shape[0]):
        if weight[k] == 0.0:
            continue
        r = residual(x, verts, params, target, k, c, g)
        for q in range(r):
            if row_active(mode, c[q]):
                energy += 0.5 * weight[k] * c[q] * c[q]
                e = abs(c[q]) / scale[k]
                if not e <= worst:
                    worst = e
    return energy, worst


@nb.njit(fastmath=FASTMATH, inline="always")
def rows_energy(x, residual, verts, params, target, weight, mode, n_rows):
    """sum 0.5 w c^2 over active rows (``measure_rows``'s energy)."""
    return measure_rows(x, residual, verts, params, target, weight, mode, n_rows,
                        np.ones(verts.shape[0]))[0]


#: slots and data of an assembly that wants the gradient only (no matrix)
NO_SLOTS = np.zeros((0, 1, 1, 3, 3), np.int64)
NO_DATA = np.zeros(0)

"""Distance links: the stretch edges and the bend links of the paper (eq. 1-4).

A link (i, j) with rest length L has C = |x_i - x_j| - L.  Stretch links are hard
(kept at their length); bend links are push-only (the paper's buckling strength:
active only while C < 0) with stiffness k, energy 0.5 k C^2.  Both kinds live in
one ``Links`` table (edges first, then bend links) because every solver sweeps,
assembles and projects them in one pass; ``link_is_bend`` tells them apart.

Every kernel reads a link through ``link_vector`` and decides activity with
``link_active``: the per-link preamble is written once.  PD's local step
(``accumulate_projections``), the hottest loop of a frame, writes its own: it decides
a bend link's activity on the squared length, before the square root.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from paperpbd.core.jit import FASTMATH

#: a colour with fewer links than this is swept on one thread: waking the threads for
#: a parallel loop costs ~80 us here (OMP_WAIT_POLICY=PASSIVE), more than sweeping
#: 30,000 links (measured on the 2-core machine: 1k-vertex strip, 16 colours, 1.34 ms
#: a sweep in parallel against 0.09 ms on one thread; even at 100k vertices, 37,000
#: links a colour, the two were equal)
PARALLEL_MIN_LINKS = 65536


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def link_vector(x, i, j):
    """(d0, d1, d2, |d|) of the link vector d = x_i - x_j."""
    d0 = x[i, 0] - x[j, 0]
    d1 = x[i, 1] - x[j, 1]
    d2 = x[i, 2] - x[j, 2]
    return d0, d1, d2, np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@nb.njit(cache=True, inline="always")
def link_active(is_bend, c):
    """The one activity rule: stretch links always act, bend links only when compressed."""
    return (not is_bend) or c < 0.0


@nb.njit(cache=True, fastmath=FASTMATH)
def _project_link(x, inv_mass, i, j, rest, is_bend, compliance, lam, k):
    d0, d1, d2, length = link_vector(x, i, j)
    wsum = inv_mass[i] + inv_mass[j]
    if length <= 0.0 or wsum <= 0.0:
        return
    c = length - rest
    # an inactive bend link still relaxes a positive multiplier left from earlier sweeps
    if not link_active(is_bend, c) and lam[k] <= 0.0:
        return
    alpha = compliance if is_bend else 0.0
    dlam = (-c - alpha * lam[k]) / (wsum + alpha)
    if is_bend and lam[k] + dlam < 0.0:
        dlam = -lam[k]  # push only: the accumulated multiplier stays non-negative
    lam[k] += dlam
    s = dlam / length
    wi = inv_mass[i] * s
    wj = inv_mass[j] * s
    x[i, 0] += wi * d0
    x[i, 1] += wi * d1
    x[i, 2] += wi * d2
    x[j, 0] -= wj * d0
    x[j, 1] -= wj * d1
    x[j, 2] -= wj * d2


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def project_links_coloured(x, inv_mass, links, rest, is_bend, bend_compliance,
                           colour_ptr, order, iterations, lam, min_parallel=PARALLEL_MIN_LINKS):
    """Gauss-Seidel (XPBD) sweeps, colour by colour; links of one colour run in parallel.

    x: (N, 3) float64 positions, updated in place.  inv_mass: (N,) float64, 0 = pinned.
    links: (L, 2) int64.  rest: (L,) float64.  is_bend: (L,) bool.
    colour_ptr, order: colour c is order[colour_ptr[c]:colour_ptr[c+1]].
    lam: (L,) float64 accumulated XPBD multipliers (zero them to start a frame).
    min_parallel: colours with fewer links run on one thread (same result).
    """
    n_colours = colour_ptr.shape[0] - 1
    for _ in range(iterations):
        for c in range(n_colours):
            lo = colour_ptr[c]
            hi = colour_ptr[c + 1]
            if hi - lo < min_parallel:
                for t in range(hi - lo):
                    k = order[lo + t]
                    _project_link(x, inv_mass, links[k, 0], links[k, 1], rest[k],
                                  is_bend[k], bend_compliance, lam, k)
            else:
                for t in nb.prange(hi - lo):
                    k = order[lo + t]
                    _project_link(x, inv_mass, links[k, 0], links[k, 1], rest[k],
                                  is_bend[k], bend_compliance, lam, k)


@nb.njit(cache=True, fastmath=FASTMATH)
def project_links_sequential(x, inv_mass, links, rest, is_bend, bend_compliance,
                             iterations, lam):
    """Plain Gauss-Seidel in link order (the reference the coloured kernel is tested against)."""
    for _ in range(iterations):
        for k in range(links.shape[0]):
            _project_link(x, inv_mass, links[k, 0], links[k, 1], rest[k], is_bend[k],
                          bend_compliance, lam, k)


@nb.njit(cache=True, fastmath=FASTMATH)
def max_strain(x, edges, rest):
    """max_k | |x_i - x_j| - L_k | / L_k over mesh edges; NaN if any position is NaN."""
    worst = 0.0
    for k in range(edges.shape[0]):
        length = link_vector(x, edges[k, 0], edges[k, 1])[3]
        s = abs(length - rest[k]) / rest[k]
        if not s <= worst:  # also catches NaN
            worst = s
            if np.isnan(s):
                return s
    return worst


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def scatter_link_gradient(out, di, dj, f, n0, n1, n2):
    """out[di:di+3] += f n and out[dj:dj+3] -= f n, for the ends that are free (>= 0)."""
    if di >= 0:
        out[di] += f * n0
        out[di + 1] += f * n1
        out[di + 2] += f * n2
    if dj >= 0:
        out[dj] -= f * n0
        out[dj + 1] -= f * n1
        out[dj + 2] -= f * n2


@nb.njit(cache=True, fastmath=FASTMATH)
def links_second_order(x, step, links, rest, is_bend, weight, dof, out):
    """out += J(x)^T W r2 over the links active at x, r2 = C(x + step) - C(x) - J(x) step:
    what a step changes in the links' lengths beyond the linear (the stretch of a
    large turn), for the geodesic correction of a Gauss-Newton step (newton.py).

    step: (N, 3) float64 (zero at grabbed vertices).  out: (n_dof,) float64.
    """
    for k in range(links.shape[0]):
        i = links[k, 0]
        j = links[k, 1]
        d0, d1, d2, length = link_vector(x, i, j)
        if not link_active(is_bend[k], length - rest[k]) or length <= 0.0:
            continue
        s0 = step[i, 0] - step[j, 0]
        s1 = step[i, 1] - step[j, 1]
        s2 = step[i, 2] - step[j, 2]
        t0, t1, t2 = d0 + s0, d1 + s1, d2 + s2
        n0, n1, n2 = d0 / length, d1 / length, d2 / length
        r2 = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2) - length - (n0 * s0 + n1 * s1 + n2 * s2)
        scatter_link_gradient(out, dof[i], dof[j], weight[k] * r2, n0, n1, n2)


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def scatter_link_entry(slots, k, r, s, h, data):
    """Entry (r, s) of link k's 3 x 3 block h into its four vertex blocks: + on (i, i)
    and (j, j), - on (i, j) and (j, i); slots (L, 4, 3, 3), -1 where grabbed."""
    a = slots[k, 0, r, s]
    if a >= 0:
        data[a] += h
    a = slots[k, 1, r, s]
    if a >= 0:
        data[a] += h
    a = slots[k, 2, r, s]
    if a >= 0:
        data[a] -= h
    a = slots[k, 3, r, s]
    if a >= 0:
        data[a] -= h


@nb.njit(cache=True, fastmath=FASTMATH)
def add_geometric_stiffness(x, links, rest, is_bend, weight, slots, data):
    """data += the positive part of the links' geometric stiffness, w C / L (I - n n^T)
    for every stretched stretch link (C > 0): the term of the true Hessian that
    Gauss-Newton leaves out, kept where it is positive semi-definite.  A stretched
    edge resists turning; without it a Gauss-Newton step turns it too far.

    slots: (L, 4, 3, 3) as in ``assemble_links``."""
    for k in range(links.shape[0]):
        if is_bend[k]:
            continue
        i = links[k, 0]
        j = links[k, 1]
        d0, d1, d2, length = link_vector(x, i, j)
        c = length - rest[k]
        if not c > 0.0 or length <= 0.0:
            continue
        g = weight[k] * c / length
        n = (d0 / length, d1 / length, d2 / length)
        for r in range(3):
            for s in range(3):
                h = g * ((1.0 if r == s else 0.0) - n[r] * n[s])
                scatter_link_entry(slots, k, r, s, h, data)


@nb.njit(cache=True, fastmath=FASTMATH)
def assemble_links(x, links, rest, is_bend, weight, dof, slots, data, grad):
    """Gauss-Newton terms of E = sum 0.5 w_k C_k^2 over stretch and active bend links:
    grad += J^T W C, data += J^T W J (both accumulate; zero them first).

    weight: (L,) float64 w_k of each link.
    dof: (N,) int64 first dof of each free vertex, -1 if grabbed.
    slots: (L, 4, 3, 3) int64 index in ``data`` of each Hessian entry of a link's
        blocks (ii, jj, ij, ji); -1 where a block touches a grabbed vertex.
    data: (nnz,) float64 CSR values.  grad: (n_dof,) float64.
    Returns the energy.
    """
    energy = 0.0
    for k in range(links.shape[0]):
        i = links[k, 0]
        j = links[k, 1]
        d0, d1, d2, length = link_vector(x, i, j)
        c = length - rest[k]
        if not link_active(is_bend[k], c):
            continue
        w = weight[k]
        energy += 0.5 * w * c * c
        if length <= 0.0:
            continue
        n0 = d0 / length
        n1 = d1 / length
        n2 = d2 / length
        n = (n0, n1, n2)
        scatter_link_gradient(grad, dof[i], dof[j], w * c, n0, n1, n2)
        for r in range(3):
            for s in range(3):
                h = w * n[r] * n[s]
                scatter_link_entry(slots, k, r, s, h, data)
    return energy


@nb.njit(cache=True, fastmath=FASTMATH)
def links_energy(x, links, rest, is_bend, weight):
    """E = sum 0.5 w_k C_k^2 over stretch links and compressed bend links."""
    energy = 0.0
    for k in range(links.shape[0]):
        c = link_vector(x, links[k, 0], links[k, 1])[3] - rest[k]
        if link_active(is_bend[k], c):
            energy += 0.5 * weight[k] * c * c
    return energy


@nb.njit(cache=True, inline="always")
def _scatter_link(rhs, ri, rj, s, p0, p1, p2):
    """rhs[ri] += s p and rhs[rj] -= s p, for the rows that exist (>= 0)."""
    if ri >= 0:
        rhs[ri, 0] += s * p0
        rhs[ri, 1] += s * p1
        rhs[ri, 2] += s * p2
    if rj >= 0:
        rhs[rj, 0] -= s * p0
        rhs[rj, 1] -= s * p1
        rhs[rj, 2] -= s * p2


@nb.njit(cache=True, fastmath=FASTMATH)
def accumulate_projections(x, links, rest, is_bend, weight, row, force):
    """Local step of projective dynamics: force[row[i]] += w q_k, force[row[j]] -= w q_k,
    q_k = p_k - d_k, the force -grad 0.5 w |d_k - p_k|^2 that PD's global step
    solves for (solvers/pd.py).

    p_k is the link vector d_k = x_i - x_j projected on its constraint set: rescaled to
    the rest length for stretch links; for bend links (push only) left alone when not
    shorter than the rest length, else rescaled to it.  A link to a grabbed vertex
    (row -1) adds to its free end only.
    x: (N, 3) float64.  links: (L, 2) int64.  rest, weight: (L,) float64.
    is_bend: (L,) bool.  row: (N,) int64 row of each free vertex, -1 if grabbed.
    force: (F, 3) float64, accumulated into (zero it first).  Sequential: the
    scatter-add into shared vertices is not run in parallel.
    Returns the PD energy sum 0.5 w |d_k - p_k|^2 of x (its distance to the sets)
    and the max strain |C_k| / L_k over the stretch links, which the solver would
    otherwise compute in a second pass (both NaN where a stretch link's length is).
    """
    energy = 0.0
    worst = 0.0
    nan = False
    for k in range(links.shape[0]):
        i = links[k, 0]
        j = links[k, 1]
        d0 = x[i, 0] - x[j, 0]
        d1 = x[i, 1] - x[j, 1]
        d2 = x[i, 2] - x[j, 2]
        squared = d0 * d0 + d1 * d1 + d2 * d2
        r = rest[k]
        # no square root for a bend link that is not shorter than its rest length (about
        # half of them in the 10k point drag) and no division for a strain that is not
        # the largest yet: 0.58 against 0.50 ms over its 60k links
        if is_bend[k]:
            if not squared < r * r:
                continue
            length = np.sqrt(squared)
            s = r / length - 1.0 if length > 0.0 else 0.0
        else:
            length = np.sqrt(squared)
            if abs(length - r) > worst * r:
                worst = abs(length - r) / r
            elif not squared == squared:
                nan = True
            s = r / length - 1.0 if length > 0.0 else 0.0
        if s == 0.0:
            continue
        c = length - r
        energy += 0.5 * weight[k] * c * c
        _scatter_link(force, row[i], row[j], weight[k] * s, d0, d1, d2)
    if nan:
        return np.nan, np.nan
    return energy, worst


@nb.njit(cache=True, fastmath=FASTMATH)
def extrapolated_projections(x_prev, x, y, links, rest, weight, row, alpha, force):
    """The force w (p_k - d_k(y)) of a PD global step (as ``accumulate_projections``)
    at y whose link targets continue each link's last rotation: p_k = L_k R_k^alpha
    v_k, where v_k is the unit link vector in ``x`` and R_k the smallest rotation that
    took it there from ``x_prev`` (angle theta about the unit axis a = u x v / |u x
    v|): R^alpha v = cos(alpha theta) v + sin(alpha theta) a x v.  Returns the largest
    theta (rad), or inf where a link has zero length.  At alpha = 1 (a steady drag)
    that is c v + k x v with c = u . v and k = u x v, no trigonometry: 0.62 against
    2.3 ms over the 30k edges of the benchmark's 10k point drag.

    x_prev, x, y: (N, 3) float64.  links: (L, 2) int64.  rest, weight: (L,) float64.
    row: (N,) int64 row of each free vertex, -1 if grabbed.  alpha: float64, how much
    of the last rotation to continue.  force: (F, 3) float64, accumulated.
    """
    steady = abs(alpha - 1.0) <= 1e-12
    most = 0.0  # the largest 1 - cos(theta)
    for k in range(links.shape[0]):
        i = links[k, 0]
        j = links[k, 1]
        u0, u1, u2, nu = link_vector(x_prev, i, j)
        v0, v1, v2, nv = link_vector(x, i, j)
        if not (nu > 0.0 and nv > 0.0):
            return np.inf
        u0 /= nu
        u1 /= nu
        u2 /= nu
        v0 /= nv
        v1 /= nv
        v2 /= nv
        k0 = u1 * v2 - u2 * v1
        k1 = u2 * v0 - u0 * v2
        k2 = u0 * v1 - u1 * v0
        c = u0 * v0 + u1 * v1 + u2 * v2
        most = max(most, 1.0 - c)
        if steady:
            p0 = c * v0 + (k1 * v2 - k2 * v1)
            p1 = c * v1 + (k2 * v0 - k0 * v2)
            p2 = c * v2 + (k0 * v1 - k1 * v0)
        else:
            p0, p1, p2 = v0, v1, v2
            sn = np.sqrt(k0 * k0 + k1 * k1 + k2 * k2)
            if sn > 0.0:
                phi = alpha * np.arctan2(sn, c)
                cp = np.cos(phi)
                sp = np.sin(phi) / sn  # a x v = (k x v) / |k|
                p0 = cp * v0 + sp * (k1 * v2 - k2 * v1)
                p1 = cp * v1 + sp * (k2 * v0 - k0 * v2)
                p2 = cp * v2 + sp * (k0 * v1 - k1 * v0)
        s = rest[k] / np.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
        w = weight[k]
        _scatter_link(force, row[i], row[j], w, s * p0 - (y[i, 0] - y[j, 0]),
                      s * p1 - (y[i, 1] - y[j, 1]), s * p2 - (y[i, 2] - y[j, 2]))
    return np.arccos(max(-1.0, 1.0 - most))

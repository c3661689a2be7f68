"""Numba kernels of the solvers: flat arrays in, outputs last, nothing else.

Constraint convention (one for every kernel): a link (i, j) with rest length L has
C = |x_i - x_j| - L.  Stretch links are hard (compliance 0); bend links are
unilateral (they push, never pull: active only while C < 0) with compliance
1 / bend_stiffness, i.e. bend energy 0.5 * k * C**2 -- the paper's eq. 3 term.
"""

from __future__ import annotations

import numba as nb
import numpy as np

#: stumpy's fastmath set: leaves out nnan/ninf so NaN checks survive
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


#: a colour with fewer links than this is swept on one thread: waking the threads for
#: a parallel loop costs ~80 us here (OMP_WAIT_POLICY=PASSIVE), more than sweeping
#: 30,000 links (measured on the 2-core machine: 1k-vertex strip, 16 colours, 1.34 ms
#: a sweep in parallel against 0.09 ms on one thread; even at 100k vertices, 37,000
#: links a colour, the two were equal)
PARALLEL_MIN_LINKS = 65536


@nb.njit(cache=True, fastmath=FASTMATH)
def _project_link(x, inv_mass, i, j, rest, is_bend, compliance, lam, k):
    dx = x[i, 0] - x[j, 0]
    dy = x[i, 1] - x[j, 1]
    dz = x[i, 2] - x[j, 2]
    length = np.sqrt(dx * dx + dy * dy + dz * dz)
    wsum = inv_mass[i] + inv_mass[j]
    if length <= 0.0 or wsum <= 0.0:
        return
    c = length - rest
    if is_bend:
        if c >= 0.0 and lam[k] <= 0.0:
            return
        alpha = compliance
    else:
        alpha = 0.0
    dlam = (-c - alpha * lam[k]) / (wsum + alpha)
    if is_bend:
        # push only: the accumulated multiplier stays non-negative
        if lam[k] + dlam < 0.0:
            dlam = -lam[k]
    lam[k] += dlam
    s = dlam / length
    wi = inv_mass[i] * s
    wj = inv_mass[j] * s
    x[i, 0] += wi * dx
    x[i, 1] += wi * dy
    x[i, 2] += wi * dz
    x[j, 0] -= wj * dx
    x[j, 1] -= wj * dy
    x[j, 2] -= wj * dz


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def project_links_coloured(x, inv_mass, links, rest, is_bend, bend_compliance,
                           colour_ptr, order, iterations, lam, min_parallel=PARALLEL_MIN_LINKS):
    """Gauss-Seidel sweeps, colour by colour; links of one colour run in parallel.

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


@nb.njit(cache=True)
def greedy_link_colours(links, n_vertices):
    """Colour of each link such that links sharing a vertex differ; greedy, in link order."""
    n_links = links.shape[0]
    degree = np.zeros(n_vertices, np.int64)
    for k in range(n_links):
        degree[links[k, 0]] += 1
        degree[links[k, 1]] += 1
    max_colours = 2 * max(1, degree.max()) + 1
    used = np.zeros((n_vertices, max_colours), np.bool_)
    colour = np.empty(n_links, np.int64)
    for k in range(n_links):
        i = links[k, 0]
        j = links[k, 1]
        c = 0
        while used[i, c] or used[j, c]:
            c += 1
        colour[k] = c
        used[i, c] = True
        used[j, c] = True
    return colour


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def link_lengths(x, links, out):
    """out[k] = |x[links[k,0]] - x[links[k,1]]|."""
    for k in nb.prange(links.shape[0]):
        i = links[k, 0]
        j = links[k, 1]
        dx = x[i, 0] - x[j, 0]
        dy = x[i, 1] - x[j, 1]
        dz = x[i, 2] - x[j, 2]
        out[k] = np.sqrt(dx * dx + dy * dy + dz * dz)


@nb.njit(cache=True, fastmath=FASTMATH)
def max_strain(x, edges, rest):
    """max_k | |x_i - x_j| - L_k | / L_k over mesh edges; NaN if any position is NaN."""
    worst = 0.0
    for k in range(edges.shape[0]):
        i = edges[k, 0]
        j = edges[k, 1]
        dx = x[i, 0] - x[j, 0]
        dy = x[i, 1] - x[j, 1]
        dz = x[i, 2] - x[j, 2]
        s = abs(np.sqrt(dx * dx + dy * dy + dz * dz) - rest[k]) / rest[k]
        if not s <= worst:  # also catches NaN
            worst = s
            if np.isnan(s):
                return s
    return worst


@nb.njit(cache=True, fastmath=FASTMATH)
def assemble_gauss_newton(x, links, rest, is_bend, weight, dof, slots, data, grad):
    """Gauss-Newton system of E = sum 0.5 w_k C_k^2 over stretch and active bend links.

    weight: (L,) float64 w_k of each link.

    dof: (N,) int64 first dof of each free vertex, -1 if grabbed.
    slots: (L, 4, 3, 3) int64 index in ``data`` of each Hessian entry of a link's
        blocks (ii, jj, ij, ji); -1 where a block touches a grabbed vertex.
    data: (nnz,) float64 CSR values, overwritten.  grad: (n_dof,) float64, overwritten.
    Returns the energy.
    """
    data[:] = 0.0
    grad[:] = 0.0
    energy = 0.0
    for k in range(links.shape[0]):
        i = links[k, 0]
        j = links[k, 1]
        d0 = x[i, 0] - x[j, 0]
        d1 = x[i, 1] - x[j, 1]
        d2 = x[i, 2] - x[j, 2]
        length = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        c = length - rest[k]
        if is_bend[k] and c >= 0.0:
            continue
        w = weight[k]
        energy += 0.5 * w * c * c
        if length <= 0.0:
            continue
        n0 = d0 / length
        n1 = d1 / length
        n2 = d2 / length
        n = (n0, n1, n2)
        di = dof[i]
        dj = dof[j]
        wc = w * c
        if di >= 0:
            grad[di] += wc * n0
            grad[di + 1] += wc * n1
            grad[di + 2] += wc * n2
        if dj >= 0:
            grad[dj] -= wc * n0
            grad[dj + 1] -= wc * n1
            grad[dj + 2] -= wc * n2
        for r in range(3):
            for s in range(3):
                h = w * n[r] * n[s]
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
    return energy


@nb.njit(cache=True, fastmath=FASTMATH)
def link_energy(x, links, rest, is_bend, weight):
    """E = sum 0.5 w_k C_k^2 over stretch links and compressed bend links."""
    energy = 0.0
    for k in range(links.shape[0]):
        i = links[k, 0]
        j = links[k, 1]
        d0 = x[i, 0] - x[j, 0]
        d1 = x[i, 1] - x[j, 1]
        d2 = x[i, 2] - x[j, 2]
        c = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - rest[k]
        if c < 0.0 or not is_bend[k]:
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
def accumulate_projections(x, links, rest, is_bend, weight, row, rhs):
    """Local step of projective dynamics: rhs[row[i]] += w q_k, rhs[row[j]] -= w q_k.

    p_k is the link vector d_k = x_i - x_j projected on its constraint set: rescaled to
    the rest length for stretch links; for bend links (push only) left alone when not
    shorter than the rest length, else rescaled to it.  q_k = p_k for stretch links
    and q_k = p_k - d_k for bend links: the global matrix holds the stretch links only
    (half the fill of the full one), so bend links enter as the gradient term
    w (p_k - d_k) of a preconditioned step (see solvers/hybrid.py).
    x: (N, 3) float64.  links: (L, 2) int64.  rest, weight: (L,) float64.
    is_bend: (L,) bool.  row: (N,) int64 row of each free vertex, -1 if grabbed.
    rhs: (F, 3) float64, accumulated into (zero it first).  Sequential: the
    scatter-add into shared vertices is not run in parallel.
    Returns the PD energy sum 0.5 w |d_k - p_k|^2 of x (its distance to the sets)
    and the max strain |C_k| / L_k over the stretch links (NaN if a length is NaN),
    which the solver would otherwise compute in a second pass.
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
        length = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        c = length - rest[k]
        if not is_bend[k]:
            strain = abs(c) / rest[k]
            if strain > worst:
                worst = strain
            elif np.isnan(strain):
                nan = True
        if length <= 0.0:
            continue
        s = rest[k] / length
        if is_bend[k]:
            if c >= 0.0:
                continue
            s -= 1.0
        energy += 0.5 * weight[k] * c * c
        _scatter_link(rhs, row[i], row[j], weight[k] * s, d0, d1, d2)
    return energy, (np.nan if nan else worst)


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def shepard_spread(x, verts, rest, src_rest, moves, eps2):
    """x[v] += sum_g w_vg moves[g] / sum_g w_vg for v in verts, w_vg = 1 / (d_vg^2 + eps2)
    with d_vg the rest distance from v to source g (inverse-square Shepard weights).

    x: (N, 3) float64, in place.  verts: (V,) int64.  rest: (N, 2) float64.
    src_rest: (G, 2) float64 rest coordinates of the sources.  moves: (G, 3) float64.
    """
    for t in nb.prange(verts.shape[0]):
        v = verts[t]
        wsum = 0.0
        m0 = 0.0
        m1 = 0.0
        m2 = 0.0
        for g in range(src_rest.shape[0]):
            a = rest[v, 0] - src_rest[g, 0]
            b = rest[v, 1] - src_rest[g, 1]
            w = 1.0 / (a * a + b * b + eps2)
            wsum += w
            m0 += w * moves[g, 0]
            m1 += w * moves[g, 1]
            m2 += w * moves[g, 2]
        x[v, 0] += m0 / wsum
        x[v, 1] += m1 / wsum
        x[v, 2] += m2 / wsum


@nb.njit(cache=True, fastmath=FASTMATH)
def scatter_free_rows(x, solved, free_index, out):
    """out = x with rows free_index replaced by solved: out[free_index[r]] = solved[r].

    x, out: (N, 3) float64.  solved: (F, 3) float64.  free_index: (F,) int64."""
    out[:] = x
    for r in range(free_index.shape[0]):
        v = free_index[r]
        out[v, 0] = solved[r, 0]
        out[v, 1] = solved[r, 1]
        out[v, 2] = solved[r, 2]


@nb.njit(cache=True)
def _solve_small(a, b):
    """Solve a y = b for a small dense a (Gaussian elimination, partial pivoting), in
    place on copies; NaNs where a is singular (numba's np.linalg.solve would raise)."""
    a = a.copy()
    y = b.copy()
    m = y.shape[0]
    for c in range(m):
        p = c
        for r in range(c + 1, m):
            if abs(a[r, c]) > abs(a[p, c]):
                p = r
        if not abs(a[p, c]) > 0.0:
            y[:] = np.nan
            return y
        if p != c:
            for k in range(m):
                a[c, k], a[p, k] = a[p, k], a[c, k]
            y[c], y[p] = y[p], y[c]
        for r in range(c + 1, m):
            t = a[r, c] / a[c, c]
            for k in range(c, m):
                a[r, k] -= t * a[c, k]
            y[r] -= t * y[c]
    for c in range(m - 1, -1, -1):
        acc = y[c]
        for k in range(c + 1, m):
            acc -= a[c, k] * y[k]
        y[c] = acc / a[c, c]
    return y


@nb.njit(cache=True, fastmath=FASTMATH)
def anderson_mix(x, g, last, d_g, d_f, gram, state, cand):
    """One Anderson (type II) mixing of the fixed-point map G on flattened positions.

    x: (n,) the iterate; g: (n,) G(x); f = g - x is its residual.  last: (2, n) G and
    f of the previous iterate.  d_g, d_f: (m, n) ring of the last m differences of
    consecutive G and f; gram: (m, m) their f-Gram matrix, kept up to date here.
    state: (3,) int64 [count, head, have_last].  cand: (n,) out, the mixed iterate
    g - sum_k gamma_k d_g[k] with gamma = argmin |f - sum_k gamma_k d_f[k]| (normal
    equations, m x m).  Returns False when there is no history to mix yet.
    """
    n = x.shape[0]
    m = d_g.shape[0]
    count, head, have_last = state[0], state[1], state[2]
    new = have_last and m > 0
    s = head
    if new:
        head = (head + 1) % m
        count = min(count + 1, m)
    # one pass: residual, the new difference pair, its Gram row and the right-hand
    # side (the mixing is memory-bound: 300k doubles a row at 100k vertices)
    row = np.zeros(m)
    b = np.zeros(m)
    for i in range(n):
        fi = g[i] - x[i]
        if new:
            d_g[s, i] = g[i] - last[0, i]
            dfs = fi - last[1, i]
            d_f[s, i] = dfs
            for k in range(count):
                dfk = d_f[k, i]
                row[k] += dfs * dfk
                b[k] += dfk * fi
        else:
            for k in range(count):
                b[k] += d_f[k, i] * fi
        last[0, i] = g[i]
        last[1, i] = fi
    if new:
        for k in range(count):
            gram[s, k] = row[k]
            gram[k, s] = row[k]
    state[0], state[1], state[2] = count, head, 1
    if count == 0:
        return False
    a = gram[:count, :count].copy()
    trace = 0.0
    for k in range(count):
        trace += a[k, k]
    for k in range(count):
        a[k, k] += 1e-12 * trace + 1e-300
    gamma = _solve_small(a, b[:count].copy())
    for k in range(count):
        if not np.isfinite(gamma[k]):
            return False
    for i in range(n):
        acc = g[i]
        for k in range(count):
            acc -= gamma[k] * d_g[k, i]
        cand[i] = acc
    return True


@nb.njit(cache=True, fastmath=FASTMATH)
def extrapolated_projections(x_prev, x, links, rest, weight, row, alpha, rhs):
    """Right-hand side of a PD global step whose link targets continue each link's
    last rotation: p_k = L_k R_k^alpha v_k, where v_k is the unit link vector in ``x``
    and R_k the smallest rotation that took it there from ``x_prev`` (angle theta
    about the unit axis a = u x v / |u x v|): R^alpha v = cos(alpha theta) v +
    sin(alpha theta) a x v.  Returns the largest theta (rad), or inf where a link has
    zero length.

    x_prev, x: (N, 3) float64.  links: (L, 2) int64.  rest, weight: (L,) float64.
    row: (N,) int64 row of each free vertex, -1 if grabbed.  alpha: float64, how much
    of the last rotation to continue.  rhs: (F, 3) float64, accumulated.
    """
    worst = 0.0
    for k in range(links.shape[0]):
        i = links[k, 0]
        j = links[k, 1]
        u0 = x_prev[i, 0] - x_prev[j, 0]
        u1 = x_prev[i, 1] - x_prev[j, 1]
        u2 = x_prev[i, 2] - x_prev[j, 2]
        v0 = x[i, 0] - x[j, 0]
        v1 = x[i, 1] - x[j, 1]
        v2 = x[i, 2] - x[j, 2]
        nu = np.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        nv = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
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
        sn = np.sqrt(k0 * k0 + k1 * k1 + k2 * k2)
        theta = np.arctan2(sn, u0 * v0 + u1 * v1 + u2 * v2)
        worst = max(worst, theta)
        p0, p1, p2 = v0, v1, v2
        if sn > 0.0:
            phi = alpha * theta
            cp = np.cos(phi)
            sp = np.sin(phi) / sn  # a x v = (k x v) / |k|
            p0 = cp * v0 + sp * (k1 * v2 - k2 * v1)
            p1 = cp * v1 + sp * (k2 * v0 - k0 * v2)
            p2 = cp * v2 + sp * (k0 * v1 - k1 * v0)
        s = weight[k] * rest[k] / np.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
        _scatter_link(rhs, row[i], row[j], s, p0, p1, p2)
    return worst

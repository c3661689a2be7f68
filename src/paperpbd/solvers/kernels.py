"""Numba kernels of the solvers that belong to no constraint kind: the warm start's
Shepard spread, Anderson mixing and row scatter (the kinds' own
kernels are in paperpbd/constraints/).  Flat arrays in, outputs last."""

from __future__ import annotations

import numba as nb
import numpy as np

from paperpbd.core.jit import FASTMATH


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
def step_free_rows(x, step, force, free_index, out, h, metric):
    """out = x with rows free_index moved by step: out[free_index[r]] += step[r]; and in
    the same rows h = force (``metric``) or out - x (the residual ``anderson_mix``
    computes, to the bit); the other rows of h are left as they are.

    x, out, h: (N, 3) float64.  step, force: (F, 3) float64.  free_index: (F,) int64."""
    out[:] = x
    for r in range(free_index.shape[0]):
        v = free_index[r]
        for c in range(3):
            out[v, c] += step[r, c]
            h[v, c] = force[r, c] if metric else out[v, c] - x[v, c]


@nb.njit(cache=True, fastmath=FASTMATH)
def linear_rows_force(verts, coef, weight, x, row, force):
    """The force of linear rows c_k = sum_a coef[k, a] x[verts[k, a]] (one row per
    coordinate), energy 0.5 w_k |c_k|^2: force[row[v]] -= w_k coef[k, a] c_k at each
    free vertex v = verts[k, a]; returns the energy.  (Their Gram matrix's product
    with x, in scipy or in one CSR pass, cost 0.1-0.5 ms more a PD step on the 10k
    isometric sheet: 190k entries against its 30k hinges' 120k coefficients.)"""
    energy = 0.0
    for k in range(verts.shape[0]):
        c0 = 0.0
        c1 = 0.0
        c2 = 0.0
        for a in range(verts.shape[1]):
            v, q = verts[k, a], coef[k, a]
            c0 += q * x[v, 0]
            c1 += q * x[v, 1]
            c2 += q * x[v, 2]
        w = weight[k]
        energy += 0.5 * w * (c0 * c0 + c1 * c1 + c2 * c2)
        for a in range(verts.shape[1]):
            r = row[verts[k, a]]
            if r >= 0:
                f = w * coef[k, a]
                force[r, 0] -= f * c0
                force[r, 1] -= f * c1
                force[r, 2] -= f * c2
    return energy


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


#: the fastmath set without reassociation: the unrolled mixing below sums in the order
#: of the loops it replaces, so that it gives the same bits
IN_ORDER = FASTMATH - {"reassoc"}
#: the history depth whose mixing runs unrolled (pd.ANDERSON_DEPTH)
UNROLLED_DEPTH = 5


@nb.njit(cache=True, fastmath=FASTMATH)
def anderson_mix(x, g, h, last, d_g, d_f, gram, state, cand):
    """One Anderson (type II) mixing of the fixed-point map G on flattened positions,
    its least squares in the metric of PD's matrix M.

    x: (n,) the iterate; g: (n,) G(x); f = g - x is its residual, and h = M f (n,) the
    force whose solve f is (zero where f is).  last: (3, n) G, f and h of the previous
    iterate.  d_g, d_f: (m, n) ring of the last m differences of consecutive G and f;
    gram: (m, m) their Gram matrix in M, kept up to date here.  state: (3,) int64
    [count, head, have_last].  cand: (n,) out, the mixed iterate g - sum_k gamma_k
    d_g[k] with gamma = argmin |f - sum_k gamma_k d_f[k]|_M, |v|_M^2 = v . M v (normal
    equations, m x m: d_f[j] . M d_f[k] is the force difference d_h[j] . d_f[k], so only
    the newest d_h is needed, and b_k = d_f[k] . h).

    h = f gives the Euclidean least squares.  PD's frames mix in M's metric (pd.py
    SOLVE_TOLERANCE); the point drags of bench/meshes.py (120 frames to 1e-3, PD steps
    in all), Euclidean against M: Triangle-meshed pieces (L, star, disk; grab seeds 0
    and 1) 13362 -> 9207, every one fewer (1819 / 1691, 2172 / 2337, 2451 / 2892 ->
    1337 / 1284, 1545 / 1669, 1636 / 1736); the jittered strip's four meshes 4283 ->
    4364; its isometric twin 3164 / 51 -> 2918 / 35 PD / Gauss-Newton steps; the
    jittered edge drag 3043 / 27 -> 3242 / 21; the 100k strip's first 40 frames 968 ->
    754.

    At depth UNROLLED_DEPTH its two passes run unrolled, each sum in a register
    (``_first_pass5``, ``_mixed5``): in the loops over the history, each one a chain of
    loads and stores through memory, the mixing took 0.26 -> 0.09 ms at 30k unknowns
    and 8.8 -> 2.2 ms at 300k with a full history, the same bits.
    """
    n = x.shape[0]
    m = d_g.shape[0]
    count, head, have_last = state[0], state[1], state[2]
    new = have_last and m > 0
    s = head
    if new:
        head = (head + 1) % m
        count = min(count + 1, m)
    row = np.zeros(max(m, UNROLLED_DEPTH))
    b = np.zeros(max(m, UNROLLED_DEPTH))
    if new and m == UNROLLED_DEPTH:
        # the slots not filled yet read the new one again (it is in cache); their sums
        # are not used
        _first_pass5(x, g, h, last, d_g, d_f, s, d_f[0], d_f[1] if count > 1 else d_f[s],
                     d_f[2] if count > 2 else d_f[s], d_f[3] if count > 3 else d_f[s],
                     d_f[4] if count > 4 else d_f[s], row, b)
    else:
        # one pass: residual, the new difference pair, its Gram row and the right-hand
        # side (300k doubles a row at 100k vertices)
        for i in range(n):
            fi = g[i] - x[i]
            if new:
                d_g[s, i] = g[i] - last[0, i]
                d_f[s, i] = fi - last[1, i]
                dhs = h[i] - last[2, i]
                for k in range(count):
                    dfk = d_f[k, i]
                    row[k] += dhs * dfk
                    b[k] += dfk * h[i]
            else:
                for k in range(count):
                    b[k] += d_f[k, i] * h[i]
            last[0, i] = g[i]
            last[1, i] = fi
            last[2, i] = h[i]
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
    if m == UNROLLED_DEPTH:
        c = np.zeros(UNROLLED_DEPTH)
        c[:count] = gamma  # 0 for the slots not filled: acc - 0 * h is acc
        h = d_g[s]
        _mixed5(g, d_g[0], d_g[1] if count > 1 else h, d_g[2] if count > 2 else h,
                d_g[3] if count > 3 else h, d_g[4] if count > 4 else h, c, cand)
    else:
        for i in range(n):
            acc = g[i]
            for k in range(count):
                acc -= gamma[k] * d_g[k, i]
            cand[i] = acc
    return True


@nb.njit(cache=True, fastmath=IN_ORDER)
def _first_pass5(x, g, h, last, d_g, d_f, s, f0, f1, f2, f3, f4, row, b):
    """``anderson_mix``'s first pass with five history rows f0..f4 (d_f's), the new
    difference pair written into slot s: row[k] = d_h . f_k (d_h the new force
    difference), b[k] = f_k . h."""
    r0 = r1 = r2 = r3 = r4 = 0.0
    b0 = b1 = b2 = b3 = b4 = 0.0
    new_f, new_g = d_f[s], d_g[s]
    last_g, last_f, last_h = last[0], last[1], last[2]
    for i in range(x.shape[0]):
        fi = g[i] - x[i]
        hi = h[i]
        new_g[i] = g[i] - last_g[i]
        new_f[i] = fi - last_f[i]
        dhs = hi - last_h[i]
        a0, a1, a2, a3, a4 = f0[i], f1[i], f2[i], f3[i], f4[i]
        r0 += dhs * a0
        r1 += dhs * a1
        r2 += dhs * a2
        r3 += dhs * a3
        r4 += dhs * a4
        b0 += a0 * hi
        b1 += a1 * hi
        b2 += a2 * hi
        b3 += a3 * hi
        b4 += a4 * hi
        last_g[i] = g[i]
        last_f[i] = fi
        last_h[i] = hi
    row[0], row[1], row[2], row[3], row[4] = r0, r1, r2, r3, r4
    b[0], b[1], b[2], b[3], b[4] = b0, b1, b2, b3, b4


@nb.njit(cache=True, fastmath=IN_ORDER)
def _mixed5(g, h0, h1, h2, h3, h4, c, cand):
    """cand = g - sum_k c[k] h_k over five rows h0..h4 (d_g's), in order."""
    c0, c1, c2, c3, c4 = c[0], c[1], c[2], c[3], c[4]
    for i in range(g.shape[0]):
        acc = g[i]
        acc -= c0 * h0[i]
        acc -= c1 * h1[i]
        acc -= c2 * h2[i]
        acc -= c3 * h3[i]
        acc -= c4 * h4[i]
        cand[i] = acc


@nb.njit(cache=True)
def entry_slots(valid, block_slot, block):
    """Each (term, pair)'s nine slots in the matrix's data: block_slot[block[c]] for
    the c-th valid pair, -1 where a pair touches a grabbed vertex.

    valid: (P,) bool, the (term, pair)s flattened.  block_slot: (U, 3, 3) int64.
    block: (V,) int64, the block of each valid pair in order.  Returns (P, 3, 3) int64
    (numpy's masked assignment of the same took 40 ms on the 10k cone's 233k pairs).
    """
    out = np.empty((valid.shape[0], 3, 3), np.int64)
    c = 0
    for e in range(valid.shape[0]):
        if valid[e]:
            out[e] = block_slot[block[c]]
            c += 1
        else:
            out[e] = -1
    return out


@nb.njit(cache=True)
def stretch_laplacian(slots, is_bend, n):
    """The graph Laplacian of the stretch links (unit weights) in a matrix's data, (n,)
    float64: +1 on the diagonals of each link's ii and jj blocks, -1 on those of its ij
    and ji blocks, where they have a slot (slots: the links' (L, 4, 3, 3), -1 where a
    block touches a grabbed vertex).  Summed in numpy's bincount order over the same
    entries (its fancy-indexed copies took 15-20 ms of the 10k cone's pattern)."""
    out = np.zeros(n)
    for k in range(slots.shape[0]):
        if is_bend[k]:
            continue
        for q in range(4):
            sign = 1.0 if q < 2 else -1.0
            for a in range(3):
                s = slots[k, q, a, a]
                if s >= 0:
                    out[s] += sign
    return out

"""Numba kernels of the shaping operations: flat arrays in, outputs last, nothing else.

* ``segments_cross_boundary``: does a straight segment in the pattern leave the sheet?
  (the influence range of a cone, paper 4.3.3, and the non-rotating regions of a
  cylinder, paper Fig. 7).
* ``correct_springs``: the mass-spring distortion correction of paper eq. 9.
* ``turn_hinges``: a fold's rigid motion, hinge by hinge (shaping/rigid_fold.py).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from paperpbd.core.jit import FASTMATH

TWO_PI = 2.0 * np.pi


@nb.njit(cache=True, fastmath=FASTMATH)
def _ccw_angle(ux, uy, vx, vy):
    """Angle from u to v counter-clockwise, in [0, 2 pi)."""
    a = np.arctan2(ux * vy - uy * vx, ux * vx + uy * vy)
    if a < 0.0:
        a += TWO_PI
    return a


@nb.njit(cache=True, fastmath=FASTMATH)
def _inside_wedge(rest, prev, v, nxt, wx, wy, ang_tol):
    """Is direction w at boundary vertex v inside (or on the edge of) the sheet's wedge?

    The sheet lies left of the directed boundary edges prev->v->nxt, so its wedge at v
    runs counter-clockwise from (nxt - v) to (prev - v).  A zero-width wedge is a slit
    tip, whose sheet is the full turn.
    """
    ox = rest[nxt, 0] - rest[v, 0]
    oy = rest[nxt, 1] - rest[v, 1]
    ix = rest[prev, 0] - rest[v, 0]
    iy = rest[prev, 1] - rest[v, 1]
    width = _ccw_angle(ox, oy, ix, iy)
    if width <= ang_tol:
        width = TWO_PI
    a = _ccw_angle(ox, oy, wx, wy)
    if a >= TWO_PI - ang_tol:  # just clockwise of the outgoing edge: along it
        a = 0.0
    return a <= width + ang_tol


@nb.njit(cache=True, fastmath=FASTMATH)
def segments_cross_boundary(p, q, p_vertex, q_vertex, rest, corners, tol, out):
    """For each segment p[s] -> q[s], whether it leaves the closed sheet.

    p, q: (S, 2) float64 segment ends in pattern coordinates.
    p_vertex, q_vertex: (S,) int64 the vertex each end is, or -1.  At an end that is a
        vertex only that vertex's wedge counts: the other copies of a split (slit)
        vertex sit on the same spot but bound the sheet on the other side of the cut.
    rest: (N, 2) float64 pattern vertices.
    corners: (K, 3) int64 (prev, v, next) for every boundary vertex, in boundary order,
        so that (v, next) runs over every directed boundary edge (sheet on its left).
    tol: float64 length below which points count as on a line (relative to nothing:
        pass a fraction of the sheet size).
    out: (S,) bool, True where the segment crosses the boundary.

    A segment crosses when it properly intersects a boundary edge, or passes through
    (or starts/ends at) a boundary vertex in a direction outside the sheet's wedge
    there.  Running along the boundary or touching it from inside is not a crossing.
    """
    n_seg = p.shape[0]
    n_corner = corners.shape[0]
    # directions along a boundary edge to within 1e-3 rad count as along it: rounded
    # coordinates turn a 5 mm edge by 2e-4 rad (common.GEOMETRY_TOLERANCE)
    ang_tol = 1e-3
    for s in range(n_seg):
        px = p[s, 0]
        py = p[s, 1]
        dx = q[s, 0] - px
        dy = q[s, 1] - py
        seg_len = np.sqrt(dx * dx + dy * dy)
        crossed = False
        if seg_len > tol:
            ux = dx / seg_len
            uy = dy / seg_len
            for k in range(n_corner):
                v = corners[k, 1]
                nb_ = corners[k, 2]
                ax = rest[v, 0]
                ay = rest[v, 1]
                bx = rest[nb_, 0]
                by = rest[nb_, 1]
                # signed distances of a, b from the segment's line
                da = ux * (ay - py) - uy * (ax - px)
                db = ux * (by - py) - uy * (bx - px)
                ex = bx - ax
                ey = by - ay
                e_len = np.sqrt(ex * ex + ey * ey)
                if e_len > 0.0 and ((da > tol and db < -tol) or (da < -tol and db > tol)):
                    # signed distances of p, q from the edge's line
                    dp = (ex * (py - ay) - ey * (px - ax)) / e_len
                    dq = (ex * (q[s, 1] - ay) - ey * (q[s, 0] - ax)) / e_len
                    if (dp > tol and dq < -tol) or (dp < -tol and dq > tol):
                        crossed = True
                        break
                if abs(da) <= tol:
                    t = ux * (ax - px) + uy * (ay - py)  # position of v along the segment
                    if -tol <= t <= seg_len + tol:
                        prev = corners[k, 0]
                        if t <= tol and p_vertex[s] >= 0 and v != p_vertex[s]:
                            continue
                        if t >= seg_len - tol and q_vertex[s] >= 0 and v != q_vertex[s]:
                            continue
                        if t < seg_len - tol and not _inside_wedge(rest, prev, v, nb_, ux, uy,
                                                                   ang_tol):
                            crossed = True
                            break
                        if t > tol and not _inside_wedge(rest, prev, v, nb_, -ux, -uy,
                                                         ang_tol):
                            crossed = True
                            break
        out[s] = crossed


@nb.njit(cache=True, fastmath=FASTMATH)
def correct_springs(x, edges, rest, movable, stiffness, iterations, delta, count):
    """Mass-spring distortion correction (paper eq. 9): dP = k d e over every mesh edge.

    x: (N, 3) float64 positions, updated in place.
    edges: (E, 2) int64 mesh edges.  rest: (E,) float64 rest lengths.
    movable: (N,) bool, vertices the correction may move.
    stiffness: k in (0, 1]; each vertex moves by k times the mean of its edges' dP,
        which keeps the Jacobi update stable whatever the vertex degree.
    iterations: number of Jacobi sweeps.
    delta: (N, 3) float64 and count: (N,) float64 work buffers.
    Returns the largest |d| / rest seen in the last sweep.
    """
    n = x.shape[0]
    worst = 0.0
    for _ in range(iterations):
        for i in range(n):
            delta[i, 0] = 0.0
            delta[i, 1] = 0.0
            delta[i, 2] = 0.0
            count[i] = 0.0
        worst = 0.0
        for k in range(edges.shape[0]):
            i = edges[k, 0]
            j = edges[k, 1]
            ex = x[j, 0] - x[i, 0]
            ey = x[j, 1] - x[i, 1]
            ez = x[j, 2] - x[i, 2]
            length = np.sqrt(ex * ex + ey * ey + ez * ez)
            if length <= 0.0:
                continue
            d = length - rest[k]  # the spring's extension
            if abs(d) / rest[k] > worst:
                worst = abs(d) / rest[k]
            # share the correction between the ends that may move
            wi = 1.0 if movable[i] else 0.0
            wj = 1.0 if movable[j] else 0.0
            if wi + wj == 0.0:
                continue
            # dP = d e, split between the movable ends (all of it to a lone movable end)
            f = d / length / (wi + wj)
            delta[i, 0] += wi * f * ex
            delta[i, 1] += wi * f * ey
            delta[i, 2] += wi * f * ez
            delta[j, 0] -= wj * f * ex
            delta[j, 1] -= wj * f * ey
            delta[j, 2] -= wj * f * ez
            count[i] += wi
            count[j] += wj
        for i in range(n):
            if count[i] > 0.0:
                s = stiffness / count[i]
                x[i, 0] += s * delta[i, 0]
                x[i, 1] += s * delta[i, 1]
                x[i, 2] += s * delta[i, 2]
    return worst


@nb.njit(cache=True)
def _fold_angle(x, i, j, k, l):
    """FOLD's signed fold angle of hinge (i, j) with wings k, l (geometry.fold_angle)."""
    e0, e1, e2 = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
    a0, a1, a2 = x[k, 0] - x[i, 0], x[k, 1] - x[i, 1], x[k, 2] - x[i, 2]
    b0, b1, b2 = x[l, 0] - x[i, 0], x[l, 1] - x[i, 1], x[l, 2] - x[i, 2]
    na0, na1, na2 = e1 * a2 - e2 * a1, e2 * a0 - e0 * a2, e0 * a1 - e1 * a0
    nb0, nb1, nb2 = b1 * e2 - b2 * e1, b2 * e0 - b0 * e2, b0 * e1 - b1 * e0
    c0, c1, c2 = nb1 * na2 - nb2 * na1, nb2 * na0 - nb0 * na2, nb0 * na1 - nb1 * na0
    el = np.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    return np.arctan2((c0 * e0 + c1 * e1 + c2 * e2) / el, na0 * nb0 + na1 * nb1 + na2 * nb2)


@nb.njit(cache=True)
def _wrap(a):
    return (a + np.pi) % TWO_PI - np.pi


@nb.njit(cache=True)
def _rotate(x, moved, m0, m1, p, u, angle):
    c, s = np.cos(angle), np.sin(angle)
    for q in range(m0, m1):
        v = moved[q]
        r0, r1, r2 = x[v, 0] - p[0], x[v, 1] - p[1], x[v, 2] - p[2]
        d = r0 * u[0] + r1 * u[1] + r2 * u[2]
        x[v, 0] = p[0] + r0 * c + (u[1] * r2 - u[2] * r1) * s + d * u[0] * (1.0 - c)
        x[v, 1] = p[1] + r1 * c + (u[2] * r0 - u[0] * r2) * s + d * u[1] * (1.0 - c)
        x[v, 2] = p[2] + r2 * c + (u[0] * r1 - u[1] * r0) * s + d * u[2] * (1.0 - c)


@nb.njit(cache=True)
def turn_hinges(x, target, verts, unsigned, rows_ptr, rows, ends_ptr, ends, moved_ptr,
                moved, straight, probe):
    """Turn each hinge h (parents first) so that its crease rows ``rows[rows_ptr[h]:
    rows_ptr[h + 1]]`` reach their mean ``target``: the vertices ``moved[moved_ptr[h]:
    ...]`` rotate about the line through its hinge vertices ``ends[ends_ptr[h]:...]``.
    In place on ``x`` (N, 3); returns False (x part-turned) where a hinge's vertices lie
    farther than ``straight`` from their line.  A row folded over onto the other side of
    its line sees the turn reversed: each row's sign comes from a ``probe`` turn."""
    p = np.empty(3)
    u = np.empty(3)
    for h in range(len(rows_ptr) - 1):
        e0, e1 = ends_ptr[h], ends_ptr[h + 1]
        # the axis: the hinge vertex farthest from the first, and the one farthest from it
        a = ends[e0]
        best = -1.0
        for q in range(e0, e1):
            v = ends[q]
            d = (x[v, 0] - x[ends[e0], 0]) ** 2 + (x[v, 1] - x[ends[e0], 1]) ** 2 \
                + (x[v, 2] - x[ends[e0], 2]) ** 2
            if d > best:
                best, a = d, v
        b = a
        best = -1.0
        for q in range(e0, e1):
            v = ends[q]
            d = (x[v, 0] - x[a, 0]) ** 2 + (x[v, 1] - x[a, 1]) ** 2 + (x[v, 2] - x[a, 2]) ** 2
            if d > best:
                best, b = d, v
        length = np.sqrt(best)
        if not length > straight:
            return False
        for c in range(3):
            p[c] = x[a, c]
            u[c] = (x[b, c] - x[a, c]) / length
        for q in range(e0, e1):
            v = ends[q]
            r0, r1, r2 = x[v, 0] - p[0], x[v, 1] - p[1], x[v, 2] - p[2]
            c0, c1, c2 = r1 * u[2] - r2 * u[1], r2 * u[0] - r0 * u[2], r0 * u[1] - r1 * u[0]
            if c0 * c0 + c1 * c1 + c2 * c2 > straight * straight:
                return False
        m0, m1 = moved_ptr[h], moved_ptr[h + 1]
        if m1 == m0:
            continue
        r0, r1 = rows_ptr[h], rows_ptr[h + 1]
        theta = np.empty(r1 - r0)
        for q in range(r0, r1):
            k = rows[q]
            theta[q - r0] = _fold_angle(x, verts[k, 0], verts[k, 1], verts[k, 2], verts[k, 3])
        _rotate(x, moved, m0, m1, p, u, probe)
        turn = 0.0
        for q in range(r0, r1):
            k = rows[q]
            t = theta[q - r0]
            want = target[k]
            if unsigned[k]:
                want = abs(want) if t >= 0 else -abs(want)
            after = _fold_angle(x, verts[k, 0], verts[k, 1], verts[k, 2], verts[k, 3])
            sign = 1.0 if _wrap(after - t) >= 0 else -1.0
            turn += sign * _wrap(want - t)
        _rotate(x, moved, m0, m1, p, u, turn / (r1 - r0) - probe)
    return True

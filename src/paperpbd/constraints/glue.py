"""Glue constraints: a vertex held on a point, a segment or a triangle of its partner.

One constraint per glued vertex, over 4 vertices ``verts[k] = (a, b1, b2, b3)`` and
3 rows (x, y, z):

    c = t_k * (x_a - w1 x_b1 - w2 x_b2 - w3 x_b3)

point-on-point (w = 1, 0, 0), point-on-segment (w = 1 - u, u, 0), point-in-triangle
(a tab corner at barycentric w on a partner face).  Unused slots have weight 0 and
repeat vertex a.  The residual is affine in x with a constant gradient (``linear``).

params (K, 5) float64: [w1, w2, w3, s, seam]: the partner weights, the arc-length
parameter s in [0, 1] of the constraint along its seam (a zip closes them in order of
s: activate those with s <= fraction), and the index of the seam (or tab set) it
belongs to.
target (K,) float64: activation t_k, 1 = glued, 0 = open (the row is skipped).  The
default is 1; a scene zips a seam by raising t_k from 0 to 1 in order of s.

Seams (``seam_constraints``): each side of a seam is a boundary path given by
waypoints, consecutive waypoints joined by the SHORTER way along their boundary loop
(rest arc length; a tie goes the loop's own way, sheet on the left).  ``[P, Q]`` is
the path between its ends; ``[P, V, Q]`` picks the way through V; a list of
consecutive boundary vertices is that path exactly.  ``a[0]`` meets ``b[0]`` and
``a[-1]`` meets ``b[-1]``.  The two paths are paired by normalised rest arc length:
every vertex of either path is held on the partner path at the same s (point-on-point
where a partner vertex sits there within 1e-9 of s, point-on-segment otherwise).
"""

from __future__ import annotations

from collections.abc import Sequence

import numba as nb
import numpy as np

from paperpbd.constraints import rows
from paperpbd.constraints.base import RowConstraints
from paperpbd.core.jit import FASTMATH
from paperpbd.errors import PatternError
from paperpbd.pattern.marks import Seam

#: columns of a glue constraint's params
GLUE_S = 3
GLUE_SEAM = 4

#: default glue weight (energy 0.5 w |c|^2, c in length units): hard, like a stretch
#: edge (inf: each solver uses its hard weight).  At 1e3 the bend links held a rolled
#: strip's seam 5e-5 open (of a 0.025 edge) at equilibrium.
GLUE_WEIGHT = np.inf

#: relative length mismatch above which two seam paths are refused
SEAM_LENGTH_TOLERANCE = 0.01

#: two arc-length parameters closer than this pair as point-on-point
_S_TOL = 1e-9


@nb.njit(cache=True, inline="always")
def glue_residual(x, verts, params, target, k, c, g):
    """Residual and gradient of glue constraint k (module docstring): 3 rows, or 0 rows
    while the constraint is open (target 0)."""
    t = target[k]
    if t == 0.0:
        return 0
    a_count = verts.shape[1]
    a = verts[k, 0]
    for s in range(3):
        v = x[a, s]
        for b in range(1, a_count):
            v -= params[k, b - 1] * x[verts[k, b], s]
        c[s] = t * v
        for q in range(a_count):
            g[s, q, 0] = 0.0
            g[s, q, 1] = 0.0
            g[s, q, 2] = 0.0
        g[s, 0, s] = t
        for b in range(1, a_count):
            g[s, b, s] -= t * params[k, b - 1]
    return 3

# the kind's cached entry points (constraints/rows.RowKernels): the generic kernels
# (inlined into each wrapper) with
# glue_residual as a global, so that numba's cache serves them in every process


@nb.njit(cache=True, fastmath=FASTMATH)
def _glue_project(x, inv_mass, verts, params, target, compliance, mode, lam, n_rows,
                 iterations):
    rows.project_rows(x, inv_mass, glue_residual, verts, params, target, compliance, mode,
                      lam, n_rows, iterations)


@nb.njit(cache=True, fastmath=FASTMATH)
def _glue_assemble(x, verts, params, target, weight, mode, n_rows, dof, slots, data, grad):
    return rows.assemble_rows(x, glue_residual, verts, params, target, weight, mode, n_rows,
                              dof, slots, data, grad)


@nb.njit(cache=True, fastmath=FASTMATH)
def _glue_measure(x, verts, params, target, weight, mode, n_rows, scale):
    return rows.measure_rows(x, glue_residual, verts, params, target, weight, mode, n_rows, scale)


GLUE_KERNELS = rows.RowKernels(_glue_project, _glue_assemble, _glue_measure)



def glue_gaps(x: np.ndarray, glue: RowConstraints) -> np.ndarray:
    """(K,) float64 distance |x_a - sum w_b x_b| of each glue constraint at ``x`` (N, 3)
    (whatever its activation): the seam gap a metric reports."""
    x = np.asarray(x, np.float64)
    v, w = glue.verts, glue.params[:, :3]
    d = x[v[:, 0]] - np.einsum("kb,kbs->ks", w, x[v[:, 1:]])
    return np.linalg.norm(d, axis=1)


def zip_activation(glue: RowConstraints, fraction: float, seams=None) -> np.ndarray:
    """(K,) float64 activation that closes the first ``fraction`` of each seam (by its
    arc-length parameter s); constraints of seams not in ``seams`` (None = all) keep 0."""
    s = glue.params[:, GLUE_S]
    on = s <= fraction + 1e-12
    if seams is not None:
        on &= np.isin(glue.params[:, GLUE_SEAM].astype(np.int64), np.asarray(seams, np.int64))
    return on.astype(np.float64)


def _boundary(sheet):
    """(rest (N, 2), loops, vertex -> (loop, position)) of a SheetModel or Pattern."""
    if not hasattr(sheet, "boundary_loops"):
        from paperpbd.sheet import SheetModel

        sheet = SheetModel(sheet)
    where = {}
    for li, loop in enumerate(sheet.boundary_loops):
        for p, v in enumerate(loop):
            where[int(v)] = (li, p)
    return np.asarray(sheet.rest, np.float64), sheet.boundary_loops, where


def boundary_path(sheet, waypoints: Sequence[int], name: str = "path", _cache=None) -> np.ndarray:
    """(n,) int64 boundary path through ``waypoints``: consecutive waypoints joined by the
    shorter way along their boundary loop (module docstring).  ``sheet`` is a SheetModel
    or a Pattern; ``name`` names the path in messages."""
    rest, loops, where = _cache if _cache is not None else _boundary(sheet)
    way = [int(v) for v in waypoints]
    if len(way) < 2:
        raise PatternError(f"{name}: a boundary path needs at least two vertices, got {way}")
    path = [way[0]]
    for p, q in zip(way[:-1], way[1:], strict=True):
        for v in (p, q):
            if v not in where:
                raise PatternError(f"{name}: vertex {v} is not on the boundary of the sheet")
        (lp, ip), (lq, iq) = where[p], where[q]
        if lp != lq:
            raise PatternError(f"{name}: vertices {p} and {q} lie on different boundary loops "
                               f"({lp} and {lq}); a path runs along one loop")
        if p == q:
            raise PatternError(f"{name}: vertex {p} repeated; consecutive waypoints must differ")
        loop = loops[lp]
        n = len(loop)
        fwd = loop[(ip + np.arange((iq - ip) % n + 1)) % n]
        bwd = loop[(ip - np.arange((ip - iq) % n + 1)) % n]
        lf = np.linalg.norm(np.diff(rest[fwd], axis=0), axis=1).sum()
        lb = np.linalg.norm(np.diff(rest[bwd], axis=0), axis=1).sum()
        seg = fwd if lf <= lb else bwd
        path.extend(int(v) for v in seg[1:])
    out = np.asarray(path, np.int64)
    if len(np.unique(out)) != len(out):
        raise PatternError(f"{name}: the path {way} passes a vertex twice")
    return out


def _arc(rest, path):
    seg = np.linalg.norm(np.diff(rest[path], axis=0), axis=1)
    total = float(seg.sum())
    return np.concatenate([[0.0], np.cumsum(seg)]) / total, total


def _locate(s_path, s):
    """Segment m and fraction u with s_path[m] + u (s_path[m+1] - s_path[m]) = s."""
    m = int(np.clip(np.searchsorted(s_path, s, side="right") - 1, 0, len(s_path) - 2))
    u = (s - s_path[m]) / (s_path[m + 1] - s_path[m])
    return m, float(np.clip(u, 0.0, 1.0))


def pair_paths(rest: np.ndarray, a: np.ndarray, b: np.ndarray, name: str = "seam"):
    """Pair two boundary paths by normalised arc length.

    Returns (verts (K, 4) int64, weights (K, 3) float64, s (K,) float64) sorted by s,
    one constraint per vertex of either path (a vertex of b that meets a vertex of a is
    not repeated; a vertex shared by both paths where they meet makes no constraint).
    Raises PatternError when the lengths differ by more than 1% or the paths would tear
    the sheet (they share an edge, or a vertex anywhere but where they meet).
    """
    sa, la = _arc(rest, a)
    sb, lb = _arc(rest, b)
    if not (la > 0 and lb > 0):
        raise PatternError(f"{name}: a path has zero length")
    if abs(la - lb) > SEAM_LENGTH_TOLERANCE * max(la, lb):
        raise PatternError(f"{name}: the two paths differ in length by "
                           f"{100 * abs(la - lb) / max(la, lb):.3g}% ({la:.6g} and {lb:.6g}); "
                           f"glued paths must agree within {100 * SEAM_LENGTH_TOLERANCE:g}%")
    shared = set(a.tolist()) & set(b.tolist())
    meet_ok = {int(a[0])} if a[0] == b[0] else set()
    if a[-1] == b[-1]:
        meet_ok.add(int(a[-1]))
    ea = {frozenset(e) for e in zip(a[:-1].tolist(), a[1:].tolist(), strict=True)}
    eb = {frozenset(e) for e in zip(b[:-1].tolist(), b[1:].tolist(), strict=True)}
    if shared - meet_ok or ea & eb:
        v = sorted((shared - meet_ok) or set().union(*(ea & eb)))[0]
        raise PatternError(f"{name}: the two paths overlap at vertex {v}; gluing them would "
                           "tear the sheet (paths may share only the end where they meet)")
    rows = []
    for p, u_vert in enumerate(a):
        m, u = _locate(sb, sa[p])
        rows.append(_pair(int(u_vert), b, m, u, sa[p]))
    for q, v_vert in enumerate(b):
        m, u = _locate(sa, sb[q])
        if u <= _S_TOL or u >= 1 - _S_TOL:
            continue  # met by a vertex of a already
        rows.append(_pair(int(v_vert), a, m, u, sb[q]))
    rows = [r for r in rows if r is not None]
    rows.sort(key=lambda r: r[2])
    if not rows:
        return np.zeros((0, 4), np.int64), np.zeros((0, 3)), np.zeros(0)
    verts = np.array([r[0] for r in rows], np.int64)
    weights = np.array([r[1] for r in rows], np.float64)
    s = np.array([r[2] for r in rows], np.float64)
    return verts, weights, s


def _pair(v, path, m, u, s):
    if u <= _S_TOL:
        partner, w = [int(path[m])], [1.0]
    elif u >= 1 - _S_TOL:
        partner, w = [int(path[m + 1])], [1.0]
    else:
        partner, w = [int(path[m]), int(path[m + 1])], [1.0 - u, u]
    if partner == [v]:
        return None  # the paths share this vertex where they meet
    pad = 3 - len(partner)
    return [v, *partner, *([v] * pad)], w + [0.0] * pad, float(s)


def seam_constraints(sheet, seams: Sequence[Seam] | None = None,
                     weight: float = GLUE_WEIGHT) -> RowConstraints:
    """Glue constraints of ``seams`` (default: the pattern's own) on a SheetModel or
    Pattern.  Each Seam's ``a`` and ``b`` are waypoint lists (module docstring).

    A point-on-point pair that an earlier seam already holds is not repeated (the cut
    edges of a net share their end vertices).  params[:, GLUE_SEAM] is the seam's index
    in ``seams``, params[:, GLUE_S] its arc-length parameter; the target is 1 (glued).
    """
    if seams is None:
        pattern = getattr(sheet, "pattern", sheet)
        seams = pattern.seams
    cache = _boundary(sheet)
    rest = cache[0]
    verts, weights, s_all, seam_id = [], [], [], []
    seen = set()
    for si, seam in enumerate(seams):
        name = f"seam {seam.label or si}"
        a = boundary_path(sheet, seam.a, f"{name} (path a)", cache)
        b = boundary_path(sheet, seam.b, f"{name} (path b)", cache)
        v, w, s = pair_paths(rest, a, b, name)
        for q in range(len(v)):
            if w[q, 1] == 0.0:
                key = (min(v[q, 0], v[q, 1]), max(v[q, 0], v[q, 1]))
                if key in seen:
                    continue
                seen.add(key)
            verts.append(v[q])
            weights.append(w[q])
            s_all.append(s[q])
            seam_id.append(si)
    return _rows(verts, weights, s_all, seam_id, weight)


def tab_constraints(points, faces, bary, weight: float = GLUE_WEIGHT, group: int = 0,
                    n_vertices: int | None = None) -> RowConstraints:
    """Tab points held on partner faces at fixed barycentric coordinates.

    points: (T,) int64 tab vertices; faces: (T, 3) int64 the partner triangle of each;
    bary: (T, 3) float64 barycentric coordinates (each row sums to 1).  ``group`` fills
    params[:, GLUE_SEAM]; s runs 0..1 in the given order.  ``n_vertices``: the sheet's
    vertex count, to check the ids (the kernels do not).
    """
    points = np.asarray(points, np.int64).reshape(-1)
    faces = np.asarray(faces, np.int64).reshape(-1, 3)
    bary = np.asarray(bary, np.float64).reshape(-1, 3)
    if n_vertices is not None:
        ids = np.concatenate([points, faces.ravel()])
        bad = ids[(ids < 0) | (ids >= n_vertices)]
        if bad.size:
            raise PatternError(f"tab: vertex {bad[0]} is not in 0..{n_vertices - 1}")
    if not len(points) == len(faces) == len(bary):
        raise PatternError(f"tab: {len(points)} points, {len(faces)} faces and {len(bary)} "
                           "barycentric rows; give one face and one coordinate row per point")
    off = np.flatnonzero(~(np.abs(bary.sum(axis=1) - 1.0) <= 1e-9))
    if off.size:
        raise PatternError(f"tab: barycentric coordinates of point {points[off[0]]} sum to "
                           f"{bary[off[0]].sum():.12g}, not 1")
    inside = np.flatnonzero(np.isin(points, faces.ravel()) & (faces == points[:, None]).any(1))
    if inside.size:
        raise PatternError(f"tab: point {points[inside[0]]} is a corner of its own partner face")
    s = np.linspace(0.0, 1.0, len(points)) if len(points) > 1 else np.zeros(len(points))
    verts = np.column_stack([points, faces])
    return _rows(list(verts), list(bary), list(s), [group] * len(points), weight)


def _rows(verts, weights, s, seam_id, weight) -> RowConstraints:
    k = len(verts)
    verts = np.array(verts, np.int64).reshape(k, 4)
    params = np.column_stack([np.array(weights, np.float64).reshape(k, 3),
                              np.array(s, np.float64), np.array(seam_id, np.float64)])
    coef = np.column_stack([np.ones(k), -params[:, :3]])
    return RowConstraints(name="glue", verts=verts, params=params, target=np.ones(k),
                          weight=np.full(k, float(weight)), n_rows=3, residual=glue_residual,
                          coef=coef, kernels=GLUE_KERNELS)

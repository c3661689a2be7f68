"""Crease constraints: the signed fold angle of a mesh edge driven to a target.

One constraint per crease edge, over 4 vertices ``verts[k] = (i, j, k, l)``: the hinge
i, j and the two wing vertices, with triangle (i, j, k) and triangle (j, i, l) both
counter-clockwise in the pattern (printed side +z), i.e. k lies left of i -> j and l
right of it in the flat pattern.

Fold angle (FOLD's convention, ``fold_angle``): with e = x_j - x_i and the printed-side
normals n_A = e x (x_k - x_i), n_B = (x_l - x_i) x e,

    theta = atan2((n_B x n_A) . e / |e|, n_A . n_B)      in (-pi, pi]

0 when flat; positive (valley) when the wings rise towards the printed side, so that
the printed sides come together (theta = +pi: folded flat, printed sides touching);
negative (mountain) when they fall away from it.  atan2 keeps it exact and smooth
through 0 and up to +-pi; the residual wraps theta - target into (-pi, pi], so a
crease held at +-pi sees no jump where atan2 goes from +pi to -pi.

Residual (length units, one row): c = l_h * wrap(theta - target), l_h the rest hinge
length: a hinge of length l_h turned by d theta sweeps an area ~ l_h * h * d theta,
so l_h * d theta is the length that compares with a stretch link's c.  Unassigned
creases ('U') use c = l_h * (|theta| - |target|): they may fold either way (at exactly
theta = 0 the gradient of |theta| is taken as that of theta: a flat 'U' crease starts
as a valley).  Free creases ('F') make no constraint at all.

params (K, 2) float64: [l_h, unsigned (1.0 for 'U', 0.0 otherwise)].
target (K,) float64: the target fold angle in radians (a scene animates fraction x angle).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from paperpbd.constraints import rows
from paperpbd.constraints.base import RowConstraints
from paperpbd.core.geometry import fold_angle  # noqa: F401 - the crease API: its angle
from paperpbd.core.jit import FASTMATH
from paperpbd.errors import PatternError
from paperpbd.pattern.marks import Creases

#: columns of a crease constraint's params
CREASE_HINGE_LENGTH = 0
CREASE_UNSIGNED = 1

#: default weight w of a crease folded to an angle (energy 0.5 w c^2, c in length units):
#: stiff against the bend links, soft against the (hard) stretch links.  A crease drawn
#: at 0 degrees -- the faces ``flat_faces`` holds flat, a polygon's diagonals -- is
#: hard, as stretch is: card does not bend there, and a fold whose targets no folded
#: state meets has to give up crease angles, not bend the faces.  With them at this
#: weight, Origami Simulator's SVGs folded at one fraction (../shared/data/svg, flat
#: faces, every line to 0.5) ended with their faces bent by the folds' pull: miura-ori
#: a crumpled sheet, brochurefold curled (hard: both a rigid folded state), at strain
#: 1.9e-3 and 2.5e-3 after their solves (hard: 3.1e-4 and 2.6e-4)
CREASE_WEIGHT = 1e3


@nb.njit(cache=True, inline="always")
def crease_residual(x, verts, params, target, k, c, g):
    """Residual and gradient of crease k (see the module docstring); returns 1 row,
    or 0 when a wing triangle is degenerate (its fold angle is undefined)."""
    i, j, a, b = verts[k, 0], verts[k, 1], verts[k, 2], verts[k, 3]
    e0 = x[j, 0] - x[i, 0]
    e1 = x[j, 1] - x[i, 1]
    e2 = x[j, 2] - x[i, 2]
    ka0 = x[a, 0] - x[i, 0]
    ka1 = x[a, 1] - x[i, 1]
    ka2 = x[a, 2] - x[i, 2]
    lb0 = x[b, 0] - x[i, 0]
    lb1 = x[b, 1] - x[i, 1]
    lb2 = x[b, 2] - x[i, 2]
    # n_A = e x (x_k - x_i), n_B = (x_l - x_i) x e
    na0 = e1 * ka2 - e2 * ka1
    na1 = e2 * ka0 - e0 * ka2
    na2 = e0 * ka1 - e1 * ka0
    nb0 = lb1 * e2 - lb2 * e1
    nb1 = lb2 * e0 - lb0 * e2
    nb2 = lb0 * e1 - lb1 * e0
    ee = e0 * e0 + e1 * e1 + e2 * e2
    aa = na0 * na0 + na1 * na1 + na2 * na2
    bb = nb0 * nb0 + nb1 * nb1 + nb2 * nb2
    if not (ee > 0.0 and aa > 0.0 and bb > 0.0):
        return 0
    el = math.sqrt(ee)
    # (n_B x n_A) . e / |e|
    s = ((nb1 * na2 - nb2 * na1) * e0 + (nb2 * na0 - nb0 * na2) * e1
         + (nb0 * na1 - nb1 * na0) * e2) / el
    co = na0 * nb0 + na1 * nb1 + na2 * nb2
    theta = math.atan2(s, co)
    lh = params[k, 0]
    if params[k, 1] != 0.0:
        sign = 1.0 if theta >= 0.0 else -1.0
        c[0] = lh * (abs(theta) - abs(target[k]))
    else:
        sign = 1.0
        d = theta - target[k]
        # wrap into (-pi, pi]: continuous through theta = +-pi
        if d > math.pi:
            d -= 2.0 * math.pi
        elif d <= -math.pi:
            d += 2.0 * math.pi
        c[0] = lh * d
    # d theta / d x_k = |e| n_A / |n_A|^2, d theta / d x_l = |e| n_B / |n_B|^2; the hinge
    # vertices take the rest so that the gradient is translation and rotation free
    fa = sign * lh * el / aa
    fb = sign * lh * el / bb
    tk = (ka0 * e0 + ka1 * e1 + ka2 * e2) / ee  # projection of the wings on the hinge
    tl = (lb0 * e0 + lb1 * e1 + lb2 * e2) / ee
    ga0, ga1, ga2 = fa * na0, fa * na1, fa * na2
    gb0, gb1, gb2 = fb * nb0, fb * nb1, fb * nb2
    g[0, 2, 0], g[0, 2, 1], g[0, 2, 2] = ga0, ga1, ga2
    g[0, 3, 0], g[0, 3, 1], g[0, 3, 2] = gb0, gb1, gb2
    g[0, 0, 0] = -(1.0 - tk) * ga0 - (1.0 - tl) * gb0
    g[0, 0, 1] = -(1.0 - tk) * ga1 - (1.0 - tl) * gb1
    g[0, 0, 2] = -(1.0 - tk) * ga2 - (1.0 - tl) * gb2
    g[0, 1, 0] = -tk * ga0 - tl * gb0
    g[0, 1, 1] = -tk * ga1 - tl * gb1
    g[0, 1, 2] = -tk * ga2 - tl * gb2
    return 1

# the kind's cached entry points (constraints/rows.RowKernels): the generic kernels
# (inlined into each wrapper) with
# crease_residual as a global, so that numba's cache serves them in every process


@nb.njit(cache=True, fastmath=FASTMATH)
def _crease_project(x, inv_mass, verts, params, target, compliance, mode, lam, n_rows,
                 iterations):
    rows.project_rows(x, inv_mass, crease_residual, verts, params, target, compliance, mode,
                      lam, n_rows, iterations)


@nb.njit(cache=True, fastmath=FASTMATH)
def _crease_assemble(x, verts, params, target, weight, mode, n_rows, dof, slots, data, grad):
    return rows.assemble_rows(x, crease_residual, verts, params, target, weight, mode, n_rows,
                              dof, slots, data, grad)


@nb.njit(cache=True, fastmath=FASTMATH)
def _crease_measure(x, verts, params, target, weight, mode, n_rows, scale):
    return rows.measure_rows(x, crease_residual, verts, params, target, weight, mode, n_rows, scale)


CREASE_KERNELS = rows.RowKernels(_crease_project, _crease_assemble, _crease_measure)



def crease_hinges(triangles: np.ndarray, edges: np.ndarray, names=None,
                  source: str = "<pattern>") -> np.ndarray:
    """(C, 4) int64 hinges (i, j, k, l) of the mesh edges ``edges`` (C, 2).

    triangles: (M, 3) int64 counter-clockwise.  Each edge must be an interior mesh edge
    (two triangles); ``names`` (C,) names what each edge belongs to, for the message.
    """
    tri = np.asarray(triangles, np.int64)
    edges = np.asarray(edges, np.int64).reshape(-1, 2)
    n = int(max(tri.max(), edges.max(initial=-1))) + 1
    directed = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    opposite = np.concatenate([tri[:, 2], tri[:, 0], tri[:, 1]])
    key = directed[:, 0] * n + directed[:, 1]
    order = np.argsort(key)
    ks = key[order]

    def find(a, b):
        q = a * n + b
        pos = np.searchsorted(ks, q)
        ok = (pos < ks.size) & (ks[np.minimum(pos, ks.size - 1)] == q)
        return np.where(ok, opposite[order[np.minimum(pos, ks.size - 1)]], -1)

    i, j = edges[:, 0], edges[:, 1]
    wing_left = find(i, j)    # triangle (i, j, k): k left of i -> j
    wing_right = find(j, i)   # triangle (j, i, l)
    bad = np.flatnonzero((wing_left < 0) | (wing_right < 0))
    if bad.size:
        q = int(bad[0])
        what = f"crease {names[q]}" if names is not None else f"crease edge {q}"
        kind = "is not an edge of the mesh" if (wing_left[q] < 0 and wing_right[q] < 0) \
            else "lies on the boundary (a crease needs a triangle on each side)"
        raise PatternError(f"{source}: {what}: edge ({i[q]}, {j[q]}) {kind}")
    return np.stack([i, j, wing_left, wing_right], axis=1)


def crease_constraints(pattern, creases: Creases | None = None,
                       weight: float | np.ndarray | None = None) -> RowConstraints:
    """The crease constraints of a pattern (or anything with ``rest`` (N, 2),
    ``triangles`` (M, 3) and ``creases``: a Pattern or a SheetModel).

    creases: defaults to ``pattern.creases``; free creases ('F') are left out.
    weight: scalar or one per crease of ``creases`` (before the free ones are dropped);
        None: CREASE_WEIGHT, and hard (inf) for mountain and valley creases drawn at 0
        degrees (held flat).
    The returned target is each crease's full fold angle in radians; a scene scales it.
    """
    if creases is None:
        creases = pattern.creases if hasattr(pattern, "creases") else pattern.pattern.creases
    source = getattr(pattern, "source", None) or getattr(getattr(pattern, "pattern", None),
                                                         "source", "<pattern>")
    rest = np.asarray(pattern.rest, np.float64)
    if weight is None:
        flat = (np.asarray(creases.angle) == 0) & np.isin(creases.assignment, ("M", "V"))
        weight = np.where(flat, np.inf, CREASE_WEIGHT)
    weight = np.broadcast_to(np.asarray(weight, np.float64), (len(creases),))
    names = [creases.line_names[q] if q < len(creases.line_names) else f"line {q}"
             for q in creases.line]
    bad_kind = np.flatnonzero(~np.isin(creases.assignment, ("M", "V", "U", "F")))
    if bad_kind.size:
        q = int(bad_kind[0])
        raise PatternError(f"{source}: crease {names[q]}: assignment "
                           f"{creases.assignment[q]!r} is not one of M, V, U, F")
    keep = np.flatnonzero(creases.assignment != "F")
    angle = np.asarray(creases.angle, np.float64)[keep]
    bad = np.flatnonzero(~(np.abs(angle) <= 180.0))
    if bad.size:
        q = int(keep[bad[0]])
        raise PatternError(f"{source}: crease {names[q]}: fold angle {creases.angle[q]} "
                           "degrees is outside [-180, 180]")
    edges = creases.edges[keep]
    if len(keep):
        hinges = crease_hinges(pattern.triangles, edges, [names[q] for q in keep], source)
    else:
        hinges = np.zeros((0, 4), np.int64)
    lh = np.linalg.norm(rest[edges[:, 1]] - rest[edges[:, 0]], axis=1) if len(keep) \
        else np.zeros(0)
    unsigned = (creases.assignment[keep] == "U").astype(np.float64)
    return RowConstraints(
        name="crease", verts=hinges, params=np.stack([lh, unsigned], axis=1),
        target=np.radians(angle), weight=weight[keep], n_rows=1, residual=crease_residual,
        scale=np.where(lh > 0, lh, 1.0), kernels=CREASE_KERNELS)


def crease_line_near(pattern, point, creases: Creases | None = None) -> tuple[int, float]:
    """(index, distance) of the drawn crease line nearest to a rest point (x, y): the
    line of the crease edge whose segment passes closest (for ``{"creases": {"near":
    [x, y]}}``)."""
    creases = pattern.creases if creases is None else creases
    if not len(creases):
        raise PatternError(f"{getattr(pattern, 'source', '<pattern>')}: the pattern has no "
                           "creases")
    rest = np.asarray(pattern.rest, np.float64)
    p = np.asarray(point, np.float64)[:2]
    a, b = rest[creases.edges[:, 0]], rest[creases.edges[:, 1]]
    d = b - a
    u = np.clip(np.einsum("ij,ij->i", p - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    dist = np.linalg.norm(a + u[:, None] * d - p, axis=1)
    k = int(np.argmin(dist))
    return int(creases.line[k]), float(dist[k])


def crease_side(pattern, line: int, creases: Creases | None = None) -> np.ndarray:
    """(n,) int64 vertices strictly on the left side of drawn crease line ``line`` (the
    side of the wing k of its first edge), the hinge vertices left out: what a scene
    turns about the hinge to lift a flap.  The line must divide its piece in two."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    creases = pattern.creases if creases is None else creases
    source = getattr(pattern, "source", "<pattern>")
    sel = np.flatnonzero(creases.line == line)
    name = creases.line_names[line] if line < len(creases.line_names) else f"line {line}"
    if not sel.size:
        raise PatternError(f"{source}: no crease line {line}")
    tri = np.asarray(pattern.triangles, np.int64)
    hinges = crease_hinges(tri, creases.edges[sel], [name] * sel.size, source)
    m = len(tri)
    directed = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    owner = np.tile(np.arange(m), 3)
    cut = {tuple(e) for e in np.sort(creases.edges[sel], axis=1).tolist()}
    key = {(int(u), int(v)): int(t) for (u, v), t in zip(directed, owner, strict=True)}
    rows, cols = [], []
    for (u, v), t in key.items():
        s = key.get((v, u))
        if s is not None and (min(u, v), max(u, v)) not in cut:
            rows.append(t)
            cols.append(s)
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(m, m))
    _, label = connected_components(g, directed=False)
    i, j, k = hinges[0, :3]
    left = key[(int(i), int(j))]
    right = key[(int(j), int(i))]
    if label[left] == label[right]:
        raise PatternError(f"{source}: crease {name} does not divide the sheet in two (the "
                           "two sides meet around its ends); it has no side to move")
    side = np.unique(tri[label == label[left]])
    return np.setdiff1d(side, creases.edges[sel].ravel())


def crease_edge_mask(sheet, creases: Creases | None = None) -> np.ndarray:
    """(E,) bool over ``sheet.edges`` (a SheetModel): True on every crease edge, free ones
    included.  A crease carries no bend resistance: drop the bend links whose
    ``sheet.bend_hinge`` is masked (``~mask[sheet.bend_hinge]`` keeps the others)."""
    creases = sheet.pattern.creases if creases is None else creases
    edges = np.asarray(sheet.edges, np.int64)
    n = int(sheet.n_vertices)
    key = edges[:, 0] * n + edges[:, 1]
    return np.isin(key, creases.edges[:, 0] * n + creases.edges[:, 1])

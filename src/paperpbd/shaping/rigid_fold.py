"""The rigid motion of a fold, where the creases it turns cut the sheet into a tree of
regions: each region turns about its straight crease line, carrying the regions beyond
it, so that the line reaches its new angle.  A fold step's frames start from it.

Gauss-Newton alone does not find that motion.  A flat flap turned about its hinge
moves every vertex of the flap; the Levenberg-Marquardt damping (the graph Laplacian
of the edges) and the linearised rotation's second-order stretch both cost less where
only the row of triangles along the crease turns, and paper's bending is far too soft
to tell the two apart.  So a fold frame bent the faces next to its creases, and the
solve after it took them out a fraction of a percent a step: one straight line folded
to 90 degrees on a 153-vertex square, faces bent 22 degrees after its 10 frames, 1442
Gauss-Newton steps to converge to 1e-6 (``tests/test_rigid_fold.py``).

Only where that motion exists and is unique: every crease line the step turns is
straight and separates two regions (the sheet cut along the turning creases), those
regions form a tree in each piece, the grabbed vertices lie in one region of each
tree (or on its hinges), and no seam is glued (glue closes loops).  A net folding
along its tree of creases, a flap lifted about one line, a crease pattern folded one
line at a time.  Anything else -- a crease pattern folding at its interior vertices,
whose regions form loops -- has ``plan`` return None; its frames continue the last
frame's motion of each region instead (``RegionMotion``), where that brings the sheet
nearer the frame's targets: the 4.2k-vertex pop-up card (the gallery's at spacing 3.5)
1368 -> 1245 iterations, its solve after the fold 168 -> 85; the 557-vertex one 81 ->
42.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components

from paperpbd.core.geometry import rigid_align
from paperpbd.shaping.kernels import turn_hinges

#: hinge vertices farther than this (relative to the sheet size) from their line's
#: best straight line make it a curved crease: no rigid motion turns it
STRAIGHT = 1e-6
#: the small turn (radians) that tells which way each crease row's angle goes
PROBE = 1e-4


@dataclass(frozen=True)
class RigidFold:
    """The hinges of one fold step, parents before children, as CSR lists: hinge h has
    crease rows ``rows[rows_ptr[h]:rows_ptr[h + 1]]``, hinge vertices ``ends[...]`` (on
    its line) and the vertices that turn with it (its child's whole subtree)
    ``moved[...]``."""

    verts: np.ndarray  # (K, 4) crease rows' vertices
    unsigned: np.ndarray  # (K,) bool: rows whose target is on |angle|
    rows_ptr: np.ndarray
    rows: np.ndarray
    ends_ptr: np.ndarray
    ends: np.ndarray
    moved_ptr: np.ndarray
    moved: np.ndarray
    size: float  # the sheet's

    def apply(self, x: np.ndarray, target: np.ndarray) -> np.ndarray | None:
        """Positions with every hinge turned to its rows' mean ``target`` (K,) radians,
        from ``x`` (N, 3) (a new array); None where a hinge's vertices are not on one
        straight line in space (a curved crease, or faces bent across it) or a hinge has
        no length (a crushed sheet)."""
        out = np.array(x, dtype=np.float64)
        ok = turn_hinges(out, np.ascontiguousarray(target, dtype=np.float64), self.verts,
                         self.unsigned, self.rows_ptr, self.rows, self.ends_ptr, self.ends,
                         self.moved_ptr, self.moved, STRAIGHT * self.size, PROBE)
        return out if ok and np.isfinite(out).all() else None


def _csr(lists: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    ptr = np.zeros(len(lists) + 1, np.int64)
    ptr[1:] = np.cumsum([len(v) for v in lists])
    return ptr, (np.concatenate(lists).astype(np.int64) if lists else np.zeros(0, np.int64))


def plan(sheet, crease, rows: np.ndarray, grabbed: np.ndarray) -> RigidFold | None:
    """The rigid motion of a fold step turning crease ``rows`` (of the crease kind
    ``crease``) on ``sheet`` with ``grabbed`` vertices held; None where there is none
    (see the module docstring)."""
    rows = np.unique(np.asarray(rows, np.int64))
    if not rows.size:
        return None
    n_regions, region, at = regions(sheet, crease, rows)
    tri = sheet.edge_triangles
    side_a, side_b = region[tri[at, 0]], region[tri[at, 1]]
    if (side_a == side_b).any():
        return None  # a turning crease that does not cut its piece
    lo, hi = np.minimum(side_a, side_b), np.maximum(side_a, side_b)
    pairs, line_of = np.unique(lo * n_regions + hi, return_inverse=True)
    p_lo, p_hi = pairs // n_regions, pairs % n_regions
    tree = coo_matrix((np.ones(len(pairs)), (p_lo, p_hi)), shape=(n_regions, n_regions))
    n_trees, tree_of = connected_components(tree, directed=False)
    if len(pairs) != n_regions - n_trees:
        return None  # regions in a loop: the creases' angles are not free
    root = _roots(sheet, region, tree_of, n_trees, grabbed)
    if root is None:
        return None
    # vertex -> the regions of its triangles, as the smallest and largest region id
    tri_region = np.repeat(region, 3)
    corner = sheet.triangles.ravel()
    hinges = []
    sym = tree + tree.T
    for r in root:
        order, parent = breadth_first_order(sym, r, directed=False)
        below = {int(c): _subtree(order, parent, int(c)) for c in order[1:]}
        for child in order[1:]:
            child = int(child)
            pair = np.flatnonzero(((p_lo == child) & (p_hi == parent[child]))
                                  | ((p_hi == child) & (p_lo == parent[child])))
            line = rows[line_of == pair[0]]
            ends = np.unique(crease.verts[line, :2])
            inside = np.isin(tri_region, below[child])
            outside = np.zeros(sheet.n_vertices, bool)
            outside[corner[~inside]] = True
            moved = np.setdiff1d(np.unique(corner[inside]), np.flatnonzero(outside))
            hinges.append((line, ends, moved))
    rows_ptr, rows_csr = _csr([h[0] for h in hinges])
    ends_ptr, ends = _csr([h[1] for h in hinges])
    moved_ptr, moved = _csr([h[2] for h in hinges])
    return RigidFold(np.ascontiguousarray(crease.verts, np.int64),
                     np.ascontiguousarray(crease.params[:, 1] > 0), rows_ptr, rows_csr,
                     ends_ptr, ends, moved_ptr, moved, float(sheet.size))


def regions(sheet, crease, rows: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """The sheet cut along crease ``rows``: (the number of regions, each triangle's
    region, each row's index in ``sheet.edges``); triangles join across every interior
    edge that is not cut."""
    keys = sheet.edges[:, 0] * sheet.n_vertices + sheet.edges[:, 1]
    by_key = np.argsort(keys)
    hinge = np.sort(crease.verts[rows, :2], axis=1)
    at = by_key[np.searchsorted(keys[by_key], hinge[:, 0] * sheet.n_vertices + hinge[:, 1])]
    cut = np.zeros(sheet.n_edges, bool)
    cut[at] = True
    tri = sheet.edge_triangles
    join = (tri >= 0).all(axis=1) & ~cut
    n_tri = sheet.triangles.shape[0]
    graph = coo_matrix((np.ones(int(join.sum())), (tri[join, 0], tri[join, 1])),
                       shape=(n_tri, n_tri))
    n_regions, region = connected_components(graph, directed=False)
    return n_regions, region, at


class RegionMotion:
    """A fold step's frames where its regions form loops (a crease pattern folding at
    its interior vertices): each frame starts from the last frame's motion continued,
    every region's best rigid motion over that frame (``rigid_align``) applied once more, a
    vertex on a crease the mean of its regions'.  Without it a fold frame started
    where the last one ended, 1/frames of the way behind."""

    def __init__(self, sheet, crease, rows: np.ndarray):
        rows = np.unique(np.asarray(rows, np.int64))
        n_regions, region, _ = regions(sheet, crease, rows)
        corner = sheet.triangles.ravel()
        key = np.unique(np.repeat(region, 3) * sheet.n_vertices + corner)
        self.region_of, self.vertex = key // sheet.n_vertices, key % sheet.n_vertices
        self.starts = np.searchsorted(self.region_of, np.arange(n_regions + 1))
        self.count = np.bincount(self.vertex, minlength=sheet.n_vertices).astype(np.float64)

    def continued(self, before: np.ndarray, now: np.ndarray) -> np.ndarray:
        """Positions one more frame on from ``now`` (N, 3), ``before`` the frame before."""
        out = np.zeros_like(now)
        for r in range(len(self.starts) - 1):
            v = self.vertex[self.starts[r]:self.starts[r + 1]]
            out[v] += rigid_align(before[v], now[v], points=now[v])
        return out / self.count[:, None]


def _subtree(order: np.ndarray, parent: np.ndarray, top: int) -> np.ndarray:
    """The regions at and below ``top`` in a breadth-first tree."""
    keep = {top}
    for v in order:
        if int(parent[v]) in keep:
            keep.add(int(v))
    return np.fromiter(keep, np.int64)


def _roots(sheet, region, tree_of, n_trees, grabbed) -> list[int] | None:
    """The region that stays put in each tree: the one the grabbed vertices lie in (a
    grab on a hinge lies in both), else the largest; None where grabs lie in two."""
    tris = sheet.triangles
    counts = np.bincount(region, minlength=len(tree_of))
    allowed: dict[int, set] = {}
    grabbed = np.asarray(grabbed, np.int64)
    if grabbed.size:
        mask = np.isin(tris, grabbed)
        t_idx, c_idx = np.nonzero(mask)
        for v in np.unique(tris[t_idx, c_idx]):
            regs = set(region[t_idx[tris[t_idx, c_idx] == v]].tolist())
            t = int(tree_of[next(iter(regs))])
            allowed[t] = allowed.get(t, regs) & regs
            if not allowed[t]:
                return None
    roots = []
    for t in range(n_trees):
        regs = allowed.get(t)
        if regs is None:
            regs = set(np.flatnonzero(tree_of == t).tolist())
        roots.append(max(regs, key=lambda r: counts[r]))
    return roots

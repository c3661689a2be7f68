"""Re-lay a crumpled patch that a solve cannot undo.

Inextensible paper has local minima of its stretch: a patch next to a point grab folded
over itself into a knot of creases, whose edges cannot all come back to their length
without first stretching more.  A solve stops there with a few dozen edges off by
1e-3 to 1e-2 (the blob's regrab of bench/sessions.py, 5k vertices: Gauss-Newton flat
at 6.1e-3 after 50 steps, 30 edges over 1e-3 about 19 vertices, folds of 150-180
degrees among them).  Such a patch is laid again as the harmonic interpolation of the
sheet about it (each vertex the mean of its neighbours), which has no fold, and the
solve goes on from there: on that state 17 more iterations to 9.9e-7.  A frame's
Gauss-Newton does not stop there but crawls (a frame from that state: 560 steps, 28 s,
still 2.3e-3), so a frame lays the patch again once its whole-sheet Gauss-Newton has run
hybrid.py FRAME_RELAY_STEPS steps (then 39 steps, 2.2 s, 6.0e-4).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import spsolve

from paperpbd.core.geometry import edge_strain
from paperpbd.sheet import SheetModel

#: the patch: the edges strained by at least this fraction of the worst edge's strain ...
STRAINED_FRACTION = 0.1
#: ... their vertices, and this many rings of neighbours about them
RINGS = 2
#: a patch of more than this fraction of its piece is no local knot (a sheet pushed
#: together whose strain only crawls down everywhere): it is left as it is
MAX_PIECE_FRACTION = 0.2


def _adjacency(sheet: SheetModel) -> sp.csr_matrix:
    """The sheet's vertex adjacency over its mesh edges (its CSR arrays) as a matrix."""
    n = sheet.n_vertices
    return sp.csr_matrix((np.ones(len(sheet.neighbors)), sheet.neighbors,
                          sheet.neighbors_ptr), shape=(n, n))


def strained_patch(sheet: SheetModel, x: np.ndarray, held: np.ndarray,
                   rings: int = RINGS) -> np.ndarray:
    """(N,) bool: the vertices ``relay_patch`` lays again -- the ends of the edges
    strained by STRAINED_FRACTION of the worst strain or more, and RINGS rings about
    them, less the ``held`` vertices ((N,) bool), in the pieces where that patch is at
    most MAX_PIECE_FRACTION of the piece, each of its parts next to a vertex outside it
    (a part with nothing about it has nothing to interpolate)."""
    e = sheet.edges
    n = sheet.n_vertices
    strain = edge_strain(x, e, sheet.edge_rest_length)
    if not np.isfinite(strain).all() or not strain.size or strain.max() == 0.0:
        return np.zeros(n, bool)
    patch = np.zeros(n, bool)
    patch[e[strain >= STRAINED_FRACTION * strain.max()].ravel()] = True
    adjacency = _adjacency(sheet)
    for _ in range(rings):
        patch |= (adjacency @ patch) > 0
    patch &= ~held
    piece = sheet.piece
    size = np.bincount(piece, minlength=sheet.n_pieces)
    share = np.bincount(piece[patch], minlength=sheet.n_pieces) / np.maximum(size, 1)
    patch &= share[piece] <= MAX_PIECE_FRACTION
    # the parts of the patch (connected through its own edges) that touch the rest
    inside = np.flatnonzero(patch)
    if inside.size == 0:
        return patch
    _, part = connected_components(adjacency[inside][:, inside], directed=False)
    touches = (adjacency[inside] @ ~patch) > 0
    bordered = np.zeros(n, bool)
    bordered[inside] = np.isin(part, part[touches])
    return bordered


def relay_patch(sheet: SheetModel, x: np.ndarray, held: np.ndarray, rings: int = RINGS) -> int:
    """Lay the ``strained_patch`` of x ((N, 3), in place) again as the harmonic
    interpolation of the vertices about it; returns how many vertices moved."""
    patch = strained_patch(sheet, x, held, rings)
    inside = np.flatnonzero(patch)
    if inside.size == 0:
        return 0
    adjacency = _adjacency(sheet)
    rows = (sp.diags(np.asarray(adjacency.sum(axis=1)).ravel()) - adjacency).tocsr()[inside]
    outside = np.flatnonzero(~patch)
    x[inside] = spsolve(rows[:, inside].tocsc(), -(rows[:, outside] @ x[outside])) \
        .reshape(-1, 3)
    return int(inside.size)

"""Shortest distances within the flat sheet: how far apart paper lets two points go.

A sheet that is not convex -- a net's flaps, a slit, a dart -- lets two of its points
go farther apart than the straight line between them at rest, up to the length of the
shortest path that stays on the paper.  That path is the straight line where the paper
holds it; else it bends only at reflex corners of the outline (a slit's tip, a notch's
inner corner), so it is the shortest path through the graph of straight lines the
paper holds between the two points and those corners (the visibility graph, Lozano-
Perez and Wesley 1979).  Whether the paper holds a line is found by walking it from
triangle to triangle (``_visible``).

numpy and scipy, the line walk in numba (a kirigami pattern's 121 reflex corners:
7260 walks for the graph between them); 2-D rest positions.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy.sparse.csgraph import dijkstra

from paperpbd.core.topology import edge_table

#: a vertex of the outline whose triangles' angles sum to more than pi by this much
#: (radians) is a reflex corner.  Not 0: a straight side of a pattern file, its
#: coordinates rounded to 6 decimals, bends by up to 2e-4 rad at each vertex (1e-6
#: over 5 mm edges), and every such corner would be one more node of the graph of
#: lines between corners, which costs the square of their number.  A path held off by
#: a corner of less than this is at most 1e-6 (relative) longer than the straight line
REFLEX_TOLERANCE = 1e-3


class RestPaths:
    """Shortest paths on the rest layout of a triangle mesh.

    Args:
        rest: (N, 2) rest positions.
        triangles: (T, 3) vertex indices; triangles that share no edge are not joined
            (a cut's two lips, the outline).
        piece: (N,) the piece of each vertex.
    """

    def __init__(self, rest: np.ndarray, triangles: np.ndarray, piece: np.ndarray):
        self.rest = np.ascontiguousarray(np.asarray(rest, dtype=np.float64)[:, :2])
        tri = np.asarray(triangles, dtype=np.int64).copy()
        p = self.rest[tri]
        e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        area = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        tri[area < 0] = tri[area < 0][:, [0, 2, 1]]  # counter-clockwise: left and right
        self.triangles = tri
        self.piece = np.asarray(piece)
        n, nv = len(tri), len(self.rest)
        order = np.argsort(tri.ravel(), kind="stable")
        self._vt_ptr = np.searchsorted(tri.ravel()[order], np.arange(nv + 1))
        self._vt = order // 3  # the triangles about each vertex
        # the triangle across each triangle's edge k (tri[t, k] -> tri[t, k + 1]), -1
        # at a cut or the outline; half-edges come in those blocks (directed_edges)
        table = edge_table(tri)
        sides = table.edge_triangles[table.inverse]
        across = np.where(sides[:, 0] == table.owner, sides[:, 1], sides[:, 0])
        self._across = np.ascontiguousarray(across.reshape(3, n).T)
        # reflex corners: on the outline, their triangles' angles over pi
        outline = np.zeros(nv, bool)
        outline[table.boundary_edges().ravel()] = True
        u, v, w = (p[:, k] for k in range(3))
        angles = np.column_stack([_angle(v - u, w - u), _angle(w - v, u - v),
                                  _angle(u - w, v - w)])
        total = np.bincount(tri.ravel(), angles.ravel(), minlength=nv)
        self.reflex = np.flatnonzero(outline & (total > np.pi + REFLEX_TOLERANCE))
        self._reflex_graph = {}  # piece -> (its reflex corners, their visibility lengths)

    def distance(self, a: int, b: int) -> float:
        """Length of the shortest path on the paper from vertex a to vertex b (inf where
        none joins them: another piece)."""
        if a == b:
            return 0.0
        if self.piece[a] != self.piece[b]:
            return np.inf
        corners, between = self._corners(int(self.piece[a]))
        if corners.size == 0 or self.visible(a, b):  # a convex piece holds every line
            return self._length(a, b)
        m = len(corners)
        graph = np.zeros((m + 2, m + 2))
        graph[2:, 2:] = between
        for i, end in enumerate((a, b)):
            for j, c in enumerate(corners):
                if c == end or self.visible(end, c):
                    graph[i, 2 + j] = graph[2 + j, i] = self._length(end, c, edge=True)
        around = float(dijkstra(graph, indices=0)[1])
        # no way round through the corners: the line is held off only by corners under
        # REFLEX_TOLERANCE, and is the path
        return around if np.isfinite(around) else self._length(a, b)

    def _corners(self, piece: int) -> tuple[np.ndarray, np.ndarray]:
        """The piece's reflex corners and the lengths of the lines between them that
        the paper holds (0: none), made at the first query on the piece."""
        if piece not in self._reflex_graph:
            corners = self.reflex[self.piece[self.reflex] == piece]
            m = len(corners)
            between = np.zeros((m, m))
            for i in range(m):
                for j in range(i + 1, m):
                    if self.visible(corners[i], corners[j]):
                        between[i, j] = between[j, i] = \
                            self._length(corners[i], corners[j], edge=True)
            self._reflex_graph[piece] = (corners, between)
        return self._reflex_graph[piece]

    def _length(self, a: int, b: int, edge: bool = False) -> float:
        """The straight rest distance from a to b; as a graph ``edge``, at least 1e-300
        (csgraph reads a 0 in a dense graph as no edge: a cut's two lips)."""
        d = float(np.linalg.norm(self.rest[b] - self.rest[a]))
        return max(d, 1e-300) if edge else d

    def visible(self, a: int, b: int) -> bool:
        """Whether the straight line from vertex a to vertex b stays on the paper
        (touching the outline is on it): ``_visible``."""
        return bool(_visible(self.rest, self.triangles, self._across, self._vt_ptr,
                             self._vt, int(a), int(b)))


@nb.njit(cache=True)
def _visible(x, tri, across, vt_ptr, vt, a, b):
    """A walk along the line from vertex a to vertex b, triangle to triangle: through an
    edge into its neighbour, and where the line meets a vertex, on into the triangle
    about it that holds the line's direction.  It leaves the paper through an edge
    with no neighbour (``across`` -1), or at a vertex none of whose triangles holds the
    direction (the mouth of a slit, a notch's corner).  The line's parameter s runs
    from 0 at a to 1 at b.  It must end at b itself: a cut's two lips have a vertex
    each at one place, and the line that reaches the other lip's has not reached b."""
    dx, dy = x[b, 0] - x[a, 0], x[b, 1] - x[a, 1]
    dn = np.hypot(dx, dy)
    if dn == 0.0:
        return a == b  # two vertices at one place: the lips of a cut
    t, s0, vertex = -1, 0.0, a
    for _ in range(4 * len(tri) + 8):
        if vertex >= 0:  # on a vertex: on into the triangle that holds the direction
            if vertex == b:
                return True
            if s0 >= 1.0 - 1e-12:
                return False  # at b's place, on the other lip of a cut
            t = -1
            for q in range(vt_ptr[vertex], vt_ptr[vertex + 1]):
                c = vt[q]
                k = 0
                while tri[c, k] != vertex:
                    k += 1
                u, w = tri[c, (k + 1) % 3], tri[c, (k + 2) % 3]
                e1x, e1y = x[u, 0] - x[vertex, 0], x[u, 1] - x[vertex, 1]
                e2x, e2y = x[w, 0] - x[vertex, 0], x[w, 1] - x[vertex, 1]
                n1, n2 = np.hypot(e1x, e1y), np.hypot(e2x, e2y)
                # the corner's edges included: a line along the outline is on the paper
                if (e1x * dy - e1y * dx) / (n1 * dn) >= -1e-12 \
                        and (dx * e2y - dy * e2x) / (n2 * dn) >= -1e-12:
                    t = c
                    break
            if t < 0:
                return False
            vertex = -1
        s1, k, r = np.inf, -1, 0.0
        for j in range(3):
            u, w = tri[t, j], tri[t, (j + 1) % 3]
            ex, ey = x[w, 0] - x[u, 0], x[w, 1] - x[u, 1]
            den = dx * ey - dy * ex
            if abs(den) <= 1e-14 * dn * np.hypot(ex, ey):
                continue  # along the edge: its end is met through the other edges
            qx, qy = x[u, 0] - x[a, 0], x[u, 1] - x[a, 1]
            s = (qx * ey - qy * ex) / den
            rr = (qx * dy - qy * dx) / den
            if s > s0 + 1e-12 and -1e-9 <= rr <= 1.0 + 1e-9 and s < s1:
                s1, k, r = s, j, rr
        if k < 0 or s1 >= 1.0 - 1e-12:  # b's place is in this triangle: b's own
            for j in range(3):  # corner, unless it is the other lip's copy of b
                c = tri[t, j]
                if c != b and x[c, 0] == x[b, 0] and x[c, 1] == x[b, 1]:
                    return False
            return True
        s0 = s1
        if r <= 1e-9:  # through a corner: on from that vertex
            vertex = tri[t, k]
        elif r >= 1.0 - 1e-9:
            vertex = tri[t, (k + 1) % 3]
        else:
            t = across[t, k]
            if t < 0:
                return False  # out through a cut or the outline
    return False


def _angle(e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """(T,) the angle between the rows of e1 and e2 (T, 2)."""
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return np.abs(np.arctan2(cross, (e1 * e2).sum(axis=1)))

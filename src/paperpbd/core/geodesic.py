"""Shortest distances within the flat sheet: how far apart paper lets two points go.

A sheet that is not convex -- a net's flaps, a slit, a dart -- lets two of its points
go farther apart than the straight line between them at rest, up to the length of the
shortest path that stays on the paper.  That path is the straight line where the paper
holds it; else it bends only at reflex corners of the outline (a slit's tip, a notch's
inner corner), so it is the shortest path through the graph of straight lines the
paper holds between the two points and those corners (the visibility graph, Lozano-
Perez and Wesley 1979).  Whether the paper holds a line is found by walking it from
triangle to triangle.

Plain numpy and scipy; 2-D rest positions.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import dijkstra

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
        self.rest = np.asarray(rest, dtype=np.float64)[:, :2]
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
        # at a cut or the outline
        a, b = tri, np.roll(tri, -1, axis=1)
        key = (np.minimum(a, b) * nv + np.maximum(a, b)).ravel()
        order = np.argsort(key, kind="stable")
        same = key[order][1:] == key[order][:-1]
        across = -np.ones(3 * n, np.int64)
        first, second = order[:-1][same], order[1:][same]
        across[first], across[second] = second // 3, first // 3
        self._across = across.reshape(n, 3)
        # reflex corners: on the outline (an edge with no neighbour), angles over pi
        outline = np.zeros(nv, bool)
        outline[a.ravel()[across < 0]] = True
        u, v, w = (p[:, k] for k in range(3))
        angles = np.column_stack([_angle(v - u, w - u), _angle(w - v, u - v),
                                  _angle(u - w, v - w)])
        total = np.bincount(tri.ravel(), angles.ravel(), minlength=nv)
        self.reflex = np.flatnonzero(outline & (total > np.pi + REFLEX_TOLERANCE))
        self._reflex_graph = {}  # piece -> (its reflex corners, their visibility lengths)

    def _triangles_of(self, v: int) -> np.ndarray:
        return self._vt[self._vt_ptr[v]: self._vt_ptr[v + 1]]

    def distance(self, a: int, b: int) -> float:
        """Length of the shortest path on the paper from vertex a to vertex b (inf where
        none joins them: another piece)."""
        if a == b:
            return 0.0
        if self.piece[a] != self.piece[b]:
            return np.inf
        corners, between = self._corners(int(self.piece[a]))
        if corners.size == 0 or self.visible(a, b):  # a convex piece holds every line
            return float(np.linalg.norm(self.rest[b] - self.rest[a]))
        m = len(corners)
        graph = np.zeros((m + 2, m + 2))
        graph[2:, 2:] = between
        for i, end in enumerate((a, b)):
            for j, c in enumerate(corners):
                if c == end or self.visible(end, c):
                    graph[i, 2 + j] = graph[2 + j, i] = \
                        max(float(np.linalg.norm(self.rest[c] - self.rest[end])), 1e-300)
        around = float(dijkstra(graph, indices=0)[1])
        # no way round through the corners: the line is held off only by corners under
        # REFLEX_TOLERANCE, and is the path
        return around if np.isfinite(around) else float(np.linalg.norm(self.rest[b] - self.rest[a]))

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
                        between[i, j] = between[j, i] = max(float(np.linalg.norm(
                            self.rest[corners[j]] - self.rest[corners[i]])), 1e-300)
            self._reflex_graph[piece] = (corners, between)
        return self._reflex_graph[piece]

    def visible(self, a: int, b: int) -> bool:
        """Whether the straight line from vertex a to vertex b stays on the paper
        (touching the outline is on it).  A walk along the line from triangle to
        triangle: through an edge into its neighbour, and where the line meets a vertex,
        on into the triangle about it that holds the line's direction; it leaves the
        paper through an edge with no neighbour, or at a vertex none of whose triangles
        holds the direction (the mouth of a slit, a notch's corner)."""
        x, tri = self.rest, self.triangles
        pa, d = x[a], x[b] - x[a]
        if not d.any():
            return a == b  # two vertices at one place: the lips of a cut
        t, s0, vertex = -1, 0.0, a
        for _ in range(4 * len(tri) + 8):
            if vertex >= 0:  # on a vertex: on into the triangle that holds d
                if vertex == b:
                    return True
                t = self._holding(vertex, d)
                if t < 0:
                    return False
                vertex = -1
            s1, k, r = np.inf, -1, 0.0
            for j in range(3):
                u, w = x[tri[t, j]], x[tri[t, (j + 1) % 3]]
                e = w - u
                den = d[0] * e[1] - d[1] * e[0]
                if abs(den) <= 1e-14 * np.linalg.norm(d) * np.linalg.norm(e):
                    continue  # along the edge: its end is met through the other edges
                q = u - pa
                s = (q[0] * e[1] - q[1] * e[0]) / den
                rr = (q[0] * d[1] - q[1] * d[0]) / den
                if s > s0 + 1e-12 and -1e-9 <= rr <= 1 + 1e-9 and s < s1:
                    s1, k, r = s, j, rr
            if k < 0 or s1 >= 1.0 - 1e-12:
                return True  # b lies in this triangle
            s0 = s1
            if r <= 1e-9 or r >= 1.0 - 1e-9:  # through a corner: on from that vertex
                vertex = int(tri[t, k] if r <= 1e-9 else tri[t, (k + 1) % 3])
                continue
            t = int(self._across[t, k])
            if t < 0:
                return False  # out through a cut or the outline
        return False

    def _holding(self, v: int, d: np.ndarray) -> int:
        """A triangle about vertex v whose corner at v holds the direction d (its edges
        included), or -1."""
        x, tri = self.rest, self.triangles
        dn = d / np.linalg.norm(d)
        for t in self._triangles_of(v):
            k = int(np.flatnonzero(tri[t] == v)[0])
            e1 = x[tri[t, (k + 1) % 3]] - x[v]
            e2 = x[tri[t, (k + 2) % 3]] - x[v]
            e1, e2 = e1 / np.linalg.norm(e1), e2 / np.linalg.norm(e2)
            if e1[0] * dn[1] - e1[1] * dn[0] >= -1e-12 and dn[0] * e2[1] - dn[1] * e2[0] >= -1e-12:
                return int(t)
        return -1


def _angle(e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """(T,) the angle between the rows of e1 and e2 (T, 2)."""
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return np.abs(np.arctan2(cross, (e1 * e2).sum(axis=1)))

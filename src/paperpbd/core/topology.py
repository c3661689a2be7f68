"""Mesh topology every layer shares: directed edges, edges and their triangles,
boundary loops, vertex fans, connected pieces, link colouring.

Plain numpy/scipy over a triangle array (M, 3) int64; used by pattern validation
(pattern/validate.py), image meshing (pattern/image.py) and the sheet model
(sheet.py), so that each is built one way only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components


def directed_edges(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 3M half-edges of the triangles, block by block: all (t0, t1), then all
    (t1, t2), then all (t2, t0).

    Returns (directed (3M, 2) int64, owner (3M,) triangle of each, opposite (3M,) the
    triangle's vertex opposite each)."""
    tri = np.asarray(triangles)
    m = tri.shape[0]
    directed = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    opposite = np.concatenate([tri[:, 2], tri[:, 0], tri[:, 1]])
    owner = np.tile(np.arange(m), 3)
    return directed, owner, opposite


@dataclass(frozen=True)
class EdgeTable:
    """The undirected edges of a triangle mesh and what lies on each side.

    Attributes:
        directed: (3M, 2) int64 half-edges (``directed_edges`` order).
        owner: (3M,) int64 triangle of each half-edge.
        edges: (E, 2) int64 unique edges, i < j, sorted lexicographically.
        inverse: (3M,) int64 index in ``edges`` of each half-edge.
        counts: (E,) int64 how many triangles share each edge (1 boundary, 2 interior,
            more: non-manifold).
        edge_triangles: (E, 2) int64 the first two triangles on each edge (by
            half-edge order), -1 where there is none.
        edge_opposite: (E, 2) int64 the vertex of each of those triangles opposite
            the edge, -1 where there is none.
    """

    directed: np.ndarray
    owner: np.ndarray
    edges: np.ndarray
    inverse: np.ndarray
    counts: np.ndarray
    edge_triangles: np.ndarray
    edge_opposite: np.ndarray

    @property
    def interior(self) -> np.ndarray:
        """(E,) bool: edges with two triangles."""
        return self.counts == 2

    def boundary_edges(self) -> np.ndarray:
        """(K, 2) int64 the half-edges of boundary edges, as their triangles traverse them
        (for counter-clockwise triangles: the sheet on their left)."""
        return self.directed[self.counts[self.inverse] == 1]


def edge_table(triangles: np.ndarray) -> EdgeTable:
    """The EdgeTable of a triangle array (M, 3)."""
    directed, owner, opposite = directed_edges(triangles)
    edges, inv = np.unique(np.sort(directed, axis=1), axis=0, return_inverse=True)
    inv = inv.ravel()
    e = edges.shape[0]
    order = np.argsort(inv, kind="stable")
    counts = np.bincount(inv, minlength=e)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    edge_tri = -np.ones((e, 2), dtype=np.int64)
    edge_opp = -np.ones((e, 2), dtype=np.int64)
    edge_tri[:, 0] = owner[order[starts]]
    edge_opp[:, 0] = opposite[order[starts]]
    two = counts >= 2
    edge_tri[two, 1] = owner[order[starts[two] + 1]]
    edge_opp[two, 1] = opposite[order[starts[two] + 1]]
    return EdgeTable(directed, owner, edges.astype(np.int64), inv.astype(np.int64),
                     counts.astype(np.int64), edge_tri, edge_opp)


def boundary_loops(boundary_edges: np.ndarray) -> list[np.ndarray]:
    """Vertex loops (n_i,) int64 of directed boundary edges (K, 2), each in boundary
    order, starting from its smallest vertex; loops ordered by that vertex.  Each
    boundary vertex must start exactly one edge (true of a manifold mesh)."""
    nxt = {int(a): int(b) for a, b in boundary_edges}
    loops, seen = [], set()
    for start in sorted(nxt):
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt[v]
        loops.append(np.array(loop, dtype=np.int64))
    return loops


def corner_fans(triangles: np.ndarray) -> np.ndarray:
    """(3M,) int64 fan label of every corner (corner 3 t + k is vertex triangles[t, k]).

    Two corners of one vertex are in one fan when their triangles share an edge through
    that vertex (either orientation); a vertex whose corners carry two labels is a
    bow-tie (two fans touching only at it).  Labels are connected components, numbered
    from corner 0 upward."""
    tri = np.asarray(triangles)
    m = tri.shape[0]
    if m == 0:
        return np.zeros(0, np.int64)
    t = np.arange(m)
    u = np.concatenate([tri[:, 0], tri[:, 1], tri[:, 2]])
    w = np.concatenate([tri[:, 1], tri[:, 2], tri[:, 0]])
    ca = np.concatenate([3 * t, 3 * t + 1, 3 * t + 2])  # corner of u
    cb = np.concatenate([3 * t + 1, 3 * t + 2, 3 * t])  # corner of w
    key = np.minimum(u, w) * (int(tri.max()) + 1) + np.maximum(u, w)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    first = np.flatnonzero(ks[1:] == ks[:-1])  # half-edge pairs (order[first], order[first+1])
    p, q = order[first], order[first + 1]
    same = u[p] == u[q]
    a1 = np.where(same, ca[q], cb[q])
    b1 = np.where(same, cb[q], ca[q])
    rows = np.concatenate([ca[p], cb[p]])
    cols = np.concatenate([a1, b1])
    g = coo_matrix((np.ones(rows.size), (rows, cols)), shape=(3 * m, 3 * m))
    _, labels = connected_components(g, directed=False)
    return labels.astype(np.int64)


def fans_per_vertex(triangles: np.ndarray, n_vertices: int) -> np.ndarray:
    """(N,) int64 how many fans of triangles meet at each vertex (1 when manifold, 0
    when unused)."""
    labels = corner_fans(triangles)
    pairs = np.unique(np.stack([np.asarray(triangles).ravel(), labels], axis=1), axis=0)
    return np.bincount(pairs[:, 0], minlength=n_vertices)


def triangle_pieces(table: EdgeTable, n_triangles: int) -> tuple[int, np.ndarray]:
    """Connected pieces of triangles joined across shared edges: (count, label (M,)
    int64), labels numbered from triangle 0 upward."""
    two = table.counts >= 2
    pairs = table.edge_triangles[two]
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                   shape=(n_triangles, n_triangles))
    count, label = connected_components(g, directed=False)
    return int(count), label.astype(np.int64)


def vertex_adjacency(edges: np.ndarray, n_vertices: int) -> csr_matrix:
    """(N, N) symmetric CSR adjacency over the edges (E, 2), indices sorted per row."""
    e = np.asarray(edges)
    adj = coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                     shape=(n_vertices, n_vertices)).tocsr()
    adj.sort_indices()
    return adj


def vertex_pieces(adjacency: csr_matrix) -> tuple[int, np.ndarray]:
    """Connected pieces of a vertex adjacency: (count, label (N,) int64)."""
    count, label = connected_components(adjacency, directed=False)
    return int(count), label.astype(np.int64)


def colour_links(links: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """Greedy colouring so that links (L, 2) of one colour share no vertex.

    Links are coloured in order (``kernels.greedy_link_colours``); give them sorted by
    their smallest vertex to keep each colour's memory accesses roughly sequential.
    Returns (colour_ptr (C + 1,) int64, order (L,) int64): colour c is
    ``order[colour_ptr[c]:colour_ptr[c + 1]]``."""
    from paperpbd.core.kernels import greedy_link_colours

    colour = greedy_link_colours(np.ascontiguousarray(links, dtype=np.int64), int(n_vertices))
    order = np.argsort(colour, kind="stable").astype(np.int64)
    counts = np.bincount(colour)
    ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return ptr, order

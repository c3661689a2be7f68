"""SheetModel: the static topology and rest state of a pattern, built once."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from paperpbd.pattern.pattern import Pattern


def _frozen(a) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


class SheetModel:
    """Edges, bend edges, boundary loops, adjacency and constraint colouring of a pattern.

    Attributes (all read-only numpy arrays):
        rest: (N, 2) float64 rest coordinates (the pattern's).
        triangles: (M, 3) int64, counter-clockwise in the pattern.
        edges: (E, 2) int64 mesh edges, i < j.
        edge_rest_length: (E,) float64.
        edge_triangles: (E, 2) int64 triangles on each side of an edge, -1 where none.
        bend_edges: (B, 2) int64 links (k, l) between the vertices opposite each interior edge.
        bend_rest_length: (B,) float64.
        bend_hinge: (B,) int64 index in ``edges`` of the interior edge each bend edge crosses.
        boundary_edges: (K, 2) int64 directed boundary edges (sheet on the left in the pattern).
        boundary_loops: list of (n_i,) int64 vertex loops, each in boundary order.
        piece: (N,) int64 connected-piece label of every vertex; n_pieces: int.
        neighbors_ptr, neighbors: CSR vertex adjacency over mesh edges.
        links: (E + B, 2) int64, edges then bend edges: every constraint of the solver.
        link_rest_length: (E + B,) float64.
        link_is_bend: (E + B,) bool.
        link_colour_ptr, link_order: links grouped so that no two links of one
            colour share a vertex: colour c is link_order[link_colour_ptr[c]:link_colour_ptr[c+1]].
    """

    def __init__(self, pattern: Pattern):
        self.pattern = pattern
        self.rest = pattern.rest
        self.triangles = pattern.triangles
        n, tri = pattern.n_vertices, pattern.triangles
        self.n_vertices = n
        self.size = pattern.size

        m = tri.shape[0]
        directed = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
        opposite = np.concatenate([tri[:, 2], tri[:, 0], tri[:, 1]])
        owner = np.tile(np.arange(m), 3)
        und = np.sort(directed, axis=1)
        edges, inv = np.unique(und, axis=0, return_inverse=True)
        inv = inv.ravel()
        e = edges.shape[0]
        order = np.argsort(inv, kind="stable")
        counts = np.bincount(inv, minlength=e)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        edge_tri = -np.ones((e, 2), dtype=np.int64)
        edge_opp = -np.ones((e, 2), dtype=np.int64)
        edge_tri[:, 0] = owner[order[starts]]
        edge_opp[:, 0] = opposite[order[starts]]
        two = counts == 2
        edge_tri[two, 1] = owner[order[starts[two] + 1]]
        edge_opp[two, 1] = opposite[order[starts[two] + 1]]

        self.edges = _frozen(edges.astype(np.int64))
        self.edge_rest_length = _frozen(
            np.linalg.norm(self.rest[edges[:, 0]] - self.rest[edges[:, 1]], axis=1))
        self.edge_triangles = _frozen(edge_tri)

        interior = np.flatnonzero(two)
        bend = np.sort(edge_opp[interior], axis=1)
        self.bend_edges = _frozen(bend)
        self.bend_hinge = _frozen(interior)
        self.bend_rest_length = _frozen(
            np.linalg.norm(self.rest[bend[:, 0]] - self.rest[bend[:, 1]], axis=1))

        # boundary: directed edges whose reverse is absent, sheet on their left
        b_occ = np.flatnonzero(~two[inv])
        self.boundary_edges = _frozen(directed[b_occ])
        self.boundary_loops = [_frozen(loop) for loop in _loops(directed[b_occ])]

        adj = coo_matrix((np.ones(2 * e), (np.r_[edges[:, 0], edges[:, 1]],
                                           np.r_[edges[:, 1], edges[:, 0]])), shape=(n, n)).tocsr()
        adj.sort_indices()
        self.neighbors_ptr = _frozen(adj.indptr.astype(np.int64))
        self.neighbors = _frozen(adj.indices.astype(np.int64))
        self.n_pieces, piece = connected_components(adj, directed=False)
        self.piece = _frozen(piece.astype(np.int64))

        self.links = _frozen(np.concatenate([self.edges, self.bend_edges]))
        self.link_rest_length = _frozen(np.concatenate([self.edge_rest_length,
                                                        self.bend_rest_length]))
        self.link_is_bend = _frozen(np.r_[np.zeros(e, bool), np.ones(len(bend), bool)])
        ptr, order = colour_links(self.links, n)
        self.link_colour_ptr = _frozen(ptr)
        self.link_order = _frozen(order)

    @property
    def n_edges(self) -> int:
        return int(self.edges.shape[0])

    @property
    def n_colours(self) -> int:
        return int(self.link_colour_ptr.shape[0] - 1)

    def flat_positions(self) -> np.ndarray:
        """(N, 3) positions of the flat pattern at z = 0."""
        return np.column_stack([self.rest, np.zeros(self.n_vertices)])

    def vertex_normals(self, positions: np.ndarray) -> np.ndarray:
        """(N, 3) unit normals on the printed side: area-weighted average of face normals."""
        return vertex_normals(self.triangles, positions)


def vertex_normals(triangles: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """(N, 3) float64 unit area-weighted vertex normals, on the printed side (the side
    facing +z in the counter-clockwise pattern)."""
    p = positions
    fn = np.cross(p[triangles[:, 1]] - p[triangles[:, 0]], p[triangles[:, 2]] - p[triangles[:, 0]])
    vn = np.zeros_like(p)
    for k in range(3):
        np.add.at(vn, triangles[:, k], fn)
    norm = np.linalg.norm(vn, axis=1, keepdims=True)
    return vn / np.where(norm > 0, norm, 1.0)


def _loops(bedges: np.ndarray) -> list[np.ndarray]:
    nxt = {int(a): int(b) for a, b in bedges}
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


def colour_links(links: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """Greedy colouring so that links of one colour share no vertex.

    Links are taken in order of their smallest vertex, which keeps each colour's
    memory accesses roughly sequential.  Returns (colour_ptr, order).
    """
    from paperpbd.solvers.kernels import greedy_link_colours

    colour = greedy_link_colours(np.ascontiguousarray(links, dtype=np.int64), n_vertices)
    order = np.argsort(colour, kind="stable").astype(np.int64)
    counts = np.bincount(colour)
    ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return ptr, order

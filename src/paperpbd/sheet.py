"""SheetModel: the static topology and rest state of a pattern, built once."""

from __future__ import annotations

import numpy as np

from paperpbd.core.arrays import frozen
from paperpbd.core.geometry import vertex_normals
from paperpbd.core.topology import (
    boundary_loops,
    colour_links,
    edge_table,
    vertex_adjacency,
    vertex_pieces,
)
from paperpbd.pattern.pattern import Pattern

__all__ = ["SheetModel", "colour_links", "vertex_normals"]




class SheetModel:
    """Edges, bend edges, boundary loops, adjacency and constraint colouring of a pattern.

    Attributes (all read-only numpy arrays):
        rest: (N, 2) float64 rest coordinates (the pattern's).
        triangles: (M, 3) int64, counter-clockwise in the pattern.
        edges: (E, 2) int64 mesh edges, i < j.
        edge_rest_length: (E,) float64.
        edge_triangles: (E, 2) int64 triangles on each side of an edge, -1 where none.
        bend_edges: (B, 2) int64 links (k, l) between the vertices opposite each interior
            edge that is not a crease (pattern.creases: a crease folds, it does not bend).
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

        table = edge_table(tri)
        edges, e = table.edges, table.edges.shape[0]
        edge_tri, edge_opp, two = table.edge_triangles, table.edge_opposite, table.interior

        self.edges = frozen(edges.astype(np.int64))
        self.edge_rest_length = frozen(
            np.linalg.norm(self.rest[edges[:, 0]] - self.rest[edges[:, 1]], axis=1))
        self.edge_triangles = frozen(edge_tri)

        # crease edges fold: no bend link across them (the crease kind acts there instead)
        creased = np.zeros(len(two), bool)
        if len(pattern.creases):
            ce = np.sort(pattern.creases.edges, axis=1)
            se = np.sort(edges, axis=1)
            creased = np.isin(se[:, 0] * n + se[:, 1], ce[:, 0] * n + ce[:, 1])
        interior = np.flatnonzero(two & ~creased)
        bend = np.sort(edge_opp[interior], axis=1)
        self.bend_edges = frozen(bend)
        self.bend_hinge = frozen(interior)
        self.bend_rest_length = frozen(
            np.linalg.norm(self.rest[bend[:, 0]] - self.rest[bend[:, 1]], axis=1))

        # boundary: directed edges whose reverse is absent, sheet on their left
        bedges = table.boundary_edges()
        self.boundary_edges = frozen(bedges)
        self.boundary_loops = [frozen(loop) for loop in boundary_loops(bedges)]

        adj = vertex_adjacency(edges, n)
        self.neighbors_ptr = frozen(adj.indptr.astype(np.int64))
        self.neighbors = frozen(adj.indices.astype(np.int64))
        self.n_pieces, piece = vertex_pieces(adj)
        self.piece = frozen(piece)

        self.links = frozen(np.concatenate([self.edges, self.bend_edges]))
        self.link_rest_length = frozen(np.concatenate([self.edge_rest_length,
                                                        self.bend_rest_length]))
        self.link_is_bend = frozen(np.r_[np.zeros(e, bool), np.ones(len(bend), bool)])
        ptr, order = colour_links(self.links, n)
        self.link_colour_ptr = frozen(ptr)
        self.link_order = frozen(order)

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

"""Checks a pattern's arrays before anything is built from them.

Each failure raises PatternError with a message that names the source and the
element (vertex, triangle, edge) at fault.
"""

from __future__ import annotations

import numpy as np

from paperpbd.core.topology import edge_table, fans_per_vertex, triangle_pieces
from paperpbd.errors import PatternError

#: the largest coordinate a pattern may have (areas and lengths square it)
MAX_COORDINATE = 1e100


def cross2(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z-component of the cross product of (..., 2) vectors."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _fail(source: str, msg: str):
    raise PatternError(f"{source}: {msg}")


def validate_arrays(rest, triangles, uv, source: str):
    """Return (rest (N,2) float64, triangles (M,3) int64 CCW, uv or None)."""
    try:
        rest = np.array(rest, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        _fail(source, f"vertex coordinates are not numbers ({exc})")
    if rest.ndim != 2 or rest.shape[1] != 2:
        _fail(source, f"rest coordinates must be N x 2, got shape {rest.shape}")
    n = rest.shape[0]
    if n < 3:
        _fail(source, f"a pattern needs at least 3 vertices, got {n}")
    bad = np.flatnonzero(~np.isfinite(rest).all(axis=1))
    if bad.size:
        _fail(source, f"vertex {bad[0]} has a non-finite coordinate {rest[bad[0]].tolist()}"
              + (f" ({bad.size} such vertices)" if bad.size > 1 else ""))
    huge = np.flatnonzero((np.abs(rest) > MAX_COORDINATE).any(axis=1))
    if huge.size:  # their products overflow: every triangle read as of zero area
        _fail(source, f"vertex {huge[0]} has a coordinate beyond {MAX_COORDINATE:g} "
              f"{rest[huge[0]].tolist()}; scale the pattern down")

    tri = np.asarray(triangles)
    if tri.size == 0:
        _fail(source, "the mesh has no triangles")
    if tri.ndim != 2 or tri.shape[1] != 3:
        _fail(source, f"triangles must be M x 3, got shape {tri.shape}")
    if not np.issubdtype(tri.dtype, np.integer):
        if not np.all(np.isfinite(tri)) or not np.all(tri == np.round(tri)):
            _fail(source, "triangle indices must be integers")
    tri = tri.astype(np.int64)
    out = np.flatnonzero(((tri < 0) | (tri >= n)).any(axis=1))
    if out.size:
        t = out[0]
        _fail(source, f"triangle {t} refers to vertex outside 0..{n - 1} ({tri[t].tolist()})")

    repeated = np.flatnonzero((tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2])
                              | (tri[:, 0] == tri[:, 2]))
    if repeated.size:
        t = repeated[0]
        _fail(source, f"triangle {t} has zero area (vertices {', '.join(map(str, tri[t]))})")

    a, b, c = rest[tri[:, 0]], rest[tri[:, 1]], rest[tri[:, 2]]
    signed = 0.5 * cross2(b - a, c - a)
    e2 = np.maximum.reduce([((b - a) ** 2).sum(1), ((c - b) ** 2).sum(1), ((a - c) ** 2).sum(1)])
    # relative test: a triangle whose area is tiny against its longest edge squared is flat
    flat = np.flatnonzero(np.abs(signed) <= 1e-14 * e2)
    if flat.size:
        t = flat[0]
        _fail(source, f"triangle {t} has zero area (vertices {', '.join(map(str, tri[t]))})")

    key = np.sort(tri, axis=1)
    _, first, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
    if (counts > 1).any():
        dup = key[first[counts > 1][0]]
        same = np.flatnonzero((key == dup).all(axis=1))
        _fail(source, f"triangles {same[0]} and {same[1]} are duplicates (vertices "
              f"{', '.join(map(str, dup))})")

    used = np.zeros(n, dtype=bool)
    used[tri.ravel()] = True
    if not used.all():
        v = int(np.flatnonzero(~used)[0])
        _fail(source, f"vertex {v} is not used by any triangle "
              f"({int((~used).sum())} unused vertices)")

    table = _check_edges(tri, source)

    # Winding: the directed-edge check above makes orientation consistent per piece;
    # a piece wound clockwise is flipped so that +z is the printed side.
    tri = _orient_pieces(tri, table, signed, source)

    if uv is not None:
        uv = np.asarray(uv, dtype=np.float64)
        if uv.ndim != 2 or uv.shape[1] < 2 or uv.shape[0] != n:
            _fail(source, f"UVs must be {n} x 2 (one per vertex), got shape {uv.shape}")
        uv = np.ascontiguousarray(uv[:, :2])
        badu = np.flatnonzero(~np.isfinite(uv).all(axis=1))
        if badu.size:
            _fail(source, f"UV of vertex {badu[0]} is not finite")
    return rest, tri, uv


def _check_edges(tri: np.ndarray, source: str):
    table = edge_table(tri)
    if (table.counts > 2).any():
        k = int(np.flatnonzero(table.counts > 2)[0])
        tris = sorted(table.owner[table.inverse == k].tolist())
        _fail(source, f"edge ({table.edges[k][0]}, {table.edges[k][1]}) is non-manifold: "
              f"shared by {table.counts[k]} triangles ({', '.join(map(str, tris))})")
    # consistent orientation: an interior edge must be traversed once each way
    d_uniq, d_inv, d_counts = np.unique(table.directed, axis=0, return_inverse=True,
                                        return_counts=True)
    if (d_counts > 1).any():
        k = int(np.flatnonzero(d_counts > 1)[0])
        tris = sorted(table.owner[d_inv.ravel() == k].tolist())
        _fail(source, f"triangles {tris[0]} and {tris[1]} have inconsistent orientation "
              f"(both traverse edge {d_uniq[k][0]} -> {d_uniq[k][1]})")
    _check_vertex_fans(tri, source)
    return table


def _check_vertex_fans(tri: np.ndarray, source: str) -> None:
    """A vertex whose triangles form two fans touching only at it (a bow-tie) is non-manifold."""
    fans = fans_per_vertex(tri, int(tri.max()) + 1)
    bad = np.flatnonzero(fans > 1)
    if bad.size:
        _fail(source, f"vertex {bad[0]} is non-manifold: {fans[bad[0]]} separate fans of "
              "triangles meet only at it (split the vertex or join the fans)")


def _orient_pieces(tri: np.ndarray, table, signed: np.ndarray, source: str) -> np.ndarray:
    _, labels = triangle_pieces(table, tri.shape[0])
    tri = tri.copy()
    for piece in np.unique(labels):
        sel = labels == piece
        pos, neg = (signed[sel] > 0).sum(), (signed[sel] < 0).sum()
        if pos and neg:
            minority = np.flatnonzero(sel & ((signed < 0) if neg < pos else (signed > 0)))
            _fail(source, f"triangle {minority[0]} is folded over in the pattern plane "
                  "(its winding disagrees with its neighbours'; the flat pattern overlaps itself)")
        if neg:
            tri[sel] = tri[sel][:, [0, 2, 1]]
    return tri

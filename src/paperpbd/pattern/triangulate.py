"""Constrained quality triangulation of drawn lines (Shewchuk's Triangle).

A drawing is a list of ``Line``s: outlines (the paper's edge: pieces and holes), cuts
(slits inside the paper), crease lines (mountain, valley, unassigned, free) and facet
lines (ordinary mesh lines).  ``mesh_lines`` makes one mesh of all of them:

1. noding: end points closer than ``snap`` are merged (the first one drawn keeps its
   coordinates, so drawn corners survive exactly), and segments are split where they
   cross or where an end point lies on another segment;
2. a first constrained Delaunay triangulation of the noded segments (Triangle ``pc``)
   tells inside from outside: regions are flooded across every edge that is not an
   outline, and crossing an outline toggles paper / not paper (so an outline inside a
   piece is a hole, and a piece inside a hole an island);
3. a second, quality triangulation (``pq20a...``) of the segments that lie in the paper,
   with hole points in every region that is not paper;
4. slits: the vertices along a cut get one copy per side (each fan of triangles around a
   vertex, joined across edges that are not cuts, gets its own copy), so the two sides are
   separate boundary; an end of a slit inside the sheet has one fan and stays shared.

Crease lines become mesh edges exactly: every input segment is a union of mesh edges
(Triangle splits segments but never moves them), and Triangle keeps the input vertices
first and in order, so a drawn vertex keeps its drawn coordinates bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from paperpbd.errors import PatternError
from paperpbd.pattern.marks import Creases, Seam
from paperpbd.pattern.pattern import Pattern

#: kinds of drawn lines, in the order of precedence where two lines overlap
LINE_KINDS = ("outline", "cut", "M", "V", "U", "F", "facet")
CREASE_KINDS = ("M", "V", "U", "F")
#: default minimum angle of the quality triangulation, degrees (Triangle's q switch)
MIN_ANGLE = 20.0
#: default end-point merge distance, as a fraction of the drawing's diagonal
SNAP = 1e-5
#: ... and at most this fraction of it, when given (a snap as large as the drawing
#: merges every end point into one)
MAX_SNAP = 0.1
#: a crease end this close (fraction of the diagonal) to another line is a drawing slip
JOIN = 2e-3
#: refuse a spacing that would make more triangles than this (a typo, not a mesh)
MAX_TRIANGLES = 5e6
#: default spacing, as a fraction of the drawing's diagonal, when none is given
DEFAULT_SPACING_FRACTION = 1.0 / 40.0
#: two lines that meet at less than this angle (degrees) make the mesh grade down to
#: edges far shorter than the spacing next to their meeting point (no triangle there
#: can keep MIN_ANGLE), and a problem names the place where the mesh's shortest edge
#: is under TINY_FRACTION of the spacing: Origami Simulator's hypar.svg splits every
#: trapezoid by an undriven line that meets its sides at 1.2 degrees, 11,333 vertices
#: with edges down to 0.085 px at spacing 30 (1,464 without those lines, 18 px)
SMALL_ANGLE = 5.0
TINY_FRACTION = 0.05


@dataclass
class Line:
    """One drawn line.

    Attributes:
        points: (K, 2) float64 polyline vertices in drawing coordinates.
        kind: one of LINE_KINDS.
        closed: the last point joins the first.
        angle: target fold angle in degrees (FOLD sign: valley > 0) for creases; NaN else.
        name: how messages name it (an SVG element id, "FOLD edge 3", ...).
    """

    points: np.ndarray
    kind: str
    closed: bool = False
    angle: float = float("nan")
    name: str = ""

    def __post_init__(self):
        self.points = np.asarray(self.points, dtype=np.float64).reshape(-1, 2)
        if self.kind not in LINE_KINDS:
            raise ValueError(f"line kind must be one of {LINE_KINDS}, got {self.kind!r}")

    def segments(self) -> np.ndarray:
        """(S, 2, 2) the straight segments of the polyline (closing one included)."""
        p = self.points
        if self.closed and len(p) > 2:
            p = np.vstack([p, p[:1]])
        return np.stack([p[:-1], p[1:]], axis=1)


@dataclass
class Layout:
    """A meshed drawing and what was found in it.

    Attributes:
        pattern: the Pattern (creases filled; seams empty: the readers add them).
        lines: the input lines.
        problems: messages about the drawing, each naming its line (empty when clean).
        pieces, holes: counts in the final mesh / in the drawing.
        slit_lines: indices of lines that cut the paper (both sides paper).
        crease_lines: indices of crease lines that lie in the paper.
        facet_lines: indices of facet lines that lie in the paper.
        edge_line, edge_segment: (E,) for each boundary edge of the pattern (``boundary``,
            (E, 2) int64 directed so that the paper is on the left) the line and the
            line's segment it lies on (-1 where none).
    """

    pattern: Pattern
    lines: list[Line]
    problems: list[str] = field(default_factory=list)
    pieces: int = 0
    holes: int = 0
    slit_lines: list[int] = field(default_factory=list)
    crease_lines: list[int] = field(default_factory=list)
    facet_lines: list[int] = field(default_factory=list)
    boundary: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    edge_line: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    edge_segment: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def crease_counts(self) -> dict[str, int]:
        """Crease lines as drawn: mountain, valley, unassigned (U and free F), facet,
        and free (the F lines among the unassigned)."""
        kinds = [self.lines[i].kind for i in self.crease_lines]
        return {"mountain": kinds.count("M"), "valley": kinds.count("V"),
                "unassigned": kinds.count("U") + kinds.count("F"),
                "facet": len(self.facet_lines), "free": kinds.count("F")}

    def boundary_path(self, line: int, segment: int) -> np.ndarray:
        """(n,) int64 pattern vertices along one drawn outline segment, in the boundary's
        direction (paper on the left); empty when the segment is not on the boundary."""
        sel = np.flatnonzero((self.edge_line == line) & (self.edge_segment == segment))
        if not sel.size:
            return np.zeros(0, np.int64)
        e = self.boundary[sel]
        nxt = dict(zip(e[:, 0].tolist(), e[:, 1].tolist(), strict=True))
        starts = set(nxt) - set(nxt.values())
        v = starts.pop() if starts else int(e[0, 0])
        path = [v]
        while v in nxt and len(path) <= len(e):
            v = nxt[v]
            path.append(v)
        return np.array(path, np.int64)


class _Problems:
    def __init__(self, source: str, strict: bool):
        self.source, self.strict, self.messages = source, strict, []

    def add(self, msg: str, fatal: bool = True):
        if fatal and self.strict:
            raise PatternError(f"{self.source}: {msg}")
        if msg not in self.messages:
            self.messages.append(msg)


def _name(line: Line, i: int) -> str:
    return line.name or f"line {i}"


def _fmt(p) -> str:
    return f"({p[0]:.6g}, {p[1]:.6g})"


# ---------------------------------------------------------------------------- noding


def _components(n: int, pairs: np.ndarray) -> np.ndarray:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)[1]


def _merge_points(points: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Cluster points closer than ``tol``; returns (node coordinates (U, 2): the first
    point of each cluster, node of each point (P,))."""
    from scipy.spatial import cKDTree

    if len(points) == 0:
        return np.zeros((0, 2)), np.zeros(0, np.int64)
    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray") if tol > 0 else \
        np.zeros((0, 2), np.int64)
    label = _components(len(points), pairs)
    # number clusters in order of first appearance, represented by their first point
    _, first = np.unique(label, return_index=True)
    order = np.argsort(first)
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    return points[np.sort(first)], rank[label]


def _node(segs: np.ndarray, tol: float):
    """Split segments (S, 2, 2) at crossings and at end points lying on them.

    Returns (nodes (U, 2), edges (E, 2) node pairs, parent (E,) index of the input
    segment each edge comes from, crossings: list of (i, j, point) proper crossings).
    """
    from scipy.spatial import cKDTree

    s = len(segs)
    nodes, idx = _merge_points(segs.reshape(-1, 2), tol)
    ends = idx.reshape(s, 2)
    p, d = segs[:, 0], segs[:, 1] - segs[:, 0]
    length = np.linalg.norm(d, axis=1)
    splits: list[list[tuple[float, int]]] = [[] for _ in range(s)]
    # end points (nodes) lying on the interior of another segment
    tree = cKDTree(nodes)
    mid = p + 0.5 * d
    cand = tree.query_ball_point(mid, 0.5 * length + tol)
    for i, js in enumerate(cand):
        if not js or length[i] == 0:
            continue
        js = np.array([j for j in js if j != ends[i, 0] and j != ends[i, 1]], np.int64)
        if not js.size:
            continue
        q = nodes[js] - p[i]
        t = q @ d[i] / length[i] ** 2
        dist = np.abs(q[:, 0] * d[i, 1] - q[:, 1] * d[i, 0]) / length[i]
        ok = (dist <= tol) & (t * length[i] > tol) & ((1 - t) * length[i] > tol)
        splits[i] += list(zip(t[ok].tolist(), js[ok].tolist(), strict=True))
    # proper crossings, among pairs of segments whose boxes share a grid cell
    lo, hi = np.minimum(segs[:, 0], segs[:, 1]) - tol, np.maximum(segs[:, 0], segs[:, 1]) + tol
    new_pts, new_ij, crossings = [], [], []
    ii_all, jj_all = _candidate_pairs(lo, hi)
    chunk = 1 << 20
    for a in range(0, len(ii_all), chunk):
        ii, jj = ii_all[a:a + chunk], jj_all[a:a + chunk]
        ov = ((lo[ii, 0] <= hi[jj, 0]) & (hi[ii, 0] >= lo[jj, 0])
              & (lo[ii, 1] <= hi[jj, 1]) & (hi[ii, 1] >= lo[jj, 1]))
        ii, jj = ii[ov], jj[ov]
        shared = ((ends[ii, 0] == ends[jj, 0]) | (ends[ii, 0] == ends[jj, 1])
                  | (ends[ii, 1] == ends[jj, 0]) | (ends[ii, 1] == ends[jj, 1]))
        ii, jj = ii[~shared], jj[~shared]
        r, q = d[ii], d[jj]
        den = r[:, 0] * q[:, 1] - r[:, 1] * q[:, 0]
        w = p[jj] - p[ii]
        par = np.abs(den) <= 1e-12 * length[ii] * length[jj]
        den = np.where(par, 1.0, den)
        t = (w[:, 0] * q[:, 1] - w[:, 1] * q[:, 0]) / den
        u = (w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0]) / den
        ok = (~par & (t * length[ii] > tol) & ((1 - t) * length[ii] > tol)
              & (u * length[jj] > tol) & ((1 - u) * length[jj] > tol))
        for i, j, ti, uj in zip(ii[ok], jj[ok], t[ok], u[ok], strict=True):
            x = p[i] + ti * d[i]
            new_pts.append(x)
            new_ij.append((int(i), int(j), float(ti), float(uj)))
            crossings.append((int(i), int(j), x))
    if new_pts:
        new_pts = np.array(new_pts)
        near_d, near_i = tree.query(new_pts)
        extra, extra_idx = _merge_points(new_pts, tol)
        base = len(nodes)
        ids = np.where(near_d <= tol, near_i, base + extra_idx)
        nodes = np.vstack([nodes, extra])
        for (i, j, ti, uj), n in zip(new_ij, ids.tolist(), strict=True):
            splits[i].append((ti, n))
            splits[j].append((uj, n))
    edges, parent = [], []
    for i in range(s):
        chain = [ends[i, 0]] + [n for _, n in sorted(splits[i])] + [ends[i, 1]]
        for u, v in zip(chain[:-1], chain[1:], strict=True):
            if u != v:
                edges.append((u, v))
                parent.append(i)
    return nodes, np.array(edges, np.int64).reshape(-1, 2), np.array(parent, np.int64), crossings


def _candidate_pairs(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i < j) of boxes (S, 2) lo/hi that share a cell of a uniform grid (cells of
    about twice the median box size along each axis): every overlapping pair is among
    them.  One size for both axes put 20,000 parallel lines 0.004 apart into one cell,
    2e8 pairs (minutes, gigabytes); along y their boxes are flat."""
    s = len(lo)
    if s < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ext = hi - lo
    span = float(np.max(hi.max(0) - lo.min(0)))
    h = np.maximum(2.0 * np.median(ext, axis=0), max(span / 4096.0, 1e-300))
    c0 = np.floor((lo - lo.min(0)) / h).astype(np.int64)
    c1 = np.floor((hi - lo.min(0)) / h).astype(np.int64)
    w = c1[:, 0] - c0[:, 0] + 1
    n = w * (c1[:, 1] - c0[:, 1] + 1)
    seg = np.repeat(np.arange(s), n)
    local = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    cx = c0[seg, 0] + local % w[seg]
    cy = c0[seg, 1] + local // w[seg]
    key = cx * (int(c1[:, 1].max()) + 1) + cy
    o = np.argsort(key, kind="stable")
    key, seg = key[o], seg[o]
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    sizes = np.diff(np.r_[starts, len(key)])
    ii, jj = [], []
    # all pairs within each cell, grouped by cell size so that each group is one array op
    for g in np.unique(sizes[sizes > 1]):
        st = starts[sizes == g]
        a, b = np.triu_indices(int(g), 1)
        ii.append(seg[st[:, None] + a[None, :]].ravel())
        jj.append(seg[st[:, None] + b[None, :]].ravel())
    if not ii:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ii, jj = np.concatenate(ii), np.concatenate(jj)
    lo_ij, hi_ij = np.minimum(ii, jj), np.maximum(ii, jj)
    keep = lo_ij != hi_ij
    pair = np.unique(lo_ij[keep] * s + hi_ij[keep])
    return pair // s, pair % s


# ---------------------------------------------------------------------------- meshing


def _edge_keys(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    return np.minimum(a, b) * n + np.maximum(a, b)


def _lookup(keys_sorted: np.ndarray, values: np.ndarray, query: np.ndarray, missing=-1):
    if not len(keys_sorted):
        return np.full(len(query), missing, np.int64)
    pos = np.clip(np.searchsorted(keys_sorted, query), 0, len(keys_sorted) - 1)
    return np.where(keys_sorted[pos] == query, values[pos], missing)


def _tri_edges(tri: np.ndarray):
    """(3M,) first and second vertex of each triangle's edges: edge k of triangle t is
    opposite corner k (Triangle's neighbour order)."""
    a = tri[:, [1, 2, 0]].T.ravel()
    b = tri[:, [2, 0, 1]].T.ravel()
    return a, b


def _closest_lines(v: np.ndarray, tri: np.ndarray) -> str:
    """Where a mesh's shortest edge is: 'lines as close as d near (x, y)'."""
    a, b = _tri_edges(tri)
    length = np.linalg.norm(v[a] - v[b], axis=1)
    k = int(np.argmin(length))
    return f"lines as close as {length[k]:.3g} near {_fmt(0.5 * (v[a[k]] + v[b[k]]))}"


def _triangulate(vertices, segments, markers, opts, source: str, holes=None) -> dict:
    import triangle

    data = {"vertices": vertices, "segments": segments,
            "segment_markers": markers.reshape(-1, 1).astype(np.int32)}
    if holes is not None and len(holes):
        data["holes"] = np.asarray(holes, np.float64)
    # lines that span no area (one open stroke, points on one line): Triangle raises or
    # returns nothing, and either says only that it had too little to work with
    empty = f"{source}: the drawing's lines enclose no area; nothing to mesh (the " \
        "paper's outline must be a closed cut line around it)"
    try:
        out = triangle.triangulate(data, opts)
    except ValueError as e:
        raise PatternError(f"{empty}: {e}") from None
    if "triangles" not in out or len(out["triangles"]) == 0:
        raise PatternError(empty)
    return out


def mesh_lines(lines: list[Line], spacing: float | None = None, min_angle: float = MIN_ANGLE,
               snap: float | None = None, source: str = "<lines>", units: str = "",
               page: tuple[float, float, float, float] | None = None,
               strict: bool = True, cut_tabs: bool = False,
               flat_faces: bool = False) -> Layout:
    """Mesh a drawing (see the module docstring).

    Args:
        lines: the drawn lines.
        spacing: longest wanted triangle edge, in drawing units (Triangle's area bound
            a = sqrt(3)/4 spacing^2, the area of an equilateral triangle of that side;
            segments are split to at most this length first); default 1/40 of the
            drawing's diagonal.
        min_angle: smallest triangle angle in degrees (Triangle's ``q``); Triangle keeps
            it everywhere except near input angles that are smaller.
        snap: end points closer than this merge; default 1e-5 of the diagonal.
        page: (x0, y0, x1, y1) the box that maps onto uv [0, 1]^2; default the drawing's.
        strict: raise PatternError at the first problem that makes the drawing ambiguous
            (open outline, crossing outlines, a fold line ending inside the paper);
            otherwise carry on and list it in ``problems``.
        cut_tabs: cut off glue tabs (``_tabs``): their fold line becomes outline, the edge
            a seam zips where the tab would have been glued.
        flat_faces: hold the faces between the drawn lines flat, as card (a polyhedron's
            net): every interior mesh edge on no drawn line (or on a facet line) becomes a
            crease at 0 degrees
            (assignment V, one line each, named "flat face edge k"), the way unfold holds
            a polygon's diagonals; the drawn creases keep their lines first.
    """
    probs = _Problems(source, strict)
    lines = [ln for ln in lines if len(ln.points)]
    segs_l, seg_line, seg_index = [], [], []
    for i, ln in enumerate(lines):
        sg = ln.segments()
        segs_l.append(sg)
        seg_line += [i] * len(sg)
        seg_index += list(range(len(sg)))
    if not segs_l or not sum(len(s) for s in segs_l):
        raise PatternError(f"{source}: the drawing has no lines")
    segs = np.concatenate(segs_l)
    seg_line, seg_index = np.array(seg_line, np.int64), np.array(seg_index, np.int64)
    allp = segs.reshape(-1, 2)
    if not np.isfinite(allp).all():
        raise PatternError(f"{source}: {_name(lines[seg_line[0]], 0)} has a non-finite point")
    size = float(np.linalg.norm(allp.max(0) - allp.min(0)))
    if size == 0:
        raise PatternError(f"{source}: the drawing has no extent")
    tol = SNAP * size if snap is None else float(snap)
    if not 0 <= tol < MAX_SNAP * size:
        raise PatternError(f"{source}: snap must be a distance in [0, {MAX_SNAP} of the "
                           f"drawing's size {size:.4g}), got {snap}")
    spacing = DEFAULT_SPACING_FRACTION * size if spacing is None else float(spacing)
    if not spacing > 0:
        raise PatternError(f"{source}: spacing must be > 0, got {spacing}")
    if not 0 < min_angle <= 33:
        raise PatternError(f"{source}: min_angle must be in (0, 33] degrees (Triangle's "
                           f"limit), got {min_angle}")
    kind_rank = np.array([LINE_KINDS.index(ln.kind) for ln in lines], np.int64)

    nodes, edges, parent, crossings = _node(segs, tol)
    for i, j, x in crossings:
        li, lj = seg_line[i], seg_line[j]
        if lines[li].kind == "outline" and lines[lj].kind == "outline":
            if li == lj:
                probs.add(f"outline {_name(lines[li], li)} crosses itself at {_fmt(x)}")
            else:
                probs.add(f"overlapping pieces: outline {_name(lines[li], li)} crosses "
                          f"outline {_name(lines[lj], lj)} at {_fmt(x)}")
    # one edge per node pair: the line of highest precedence owns it
    nn = len(nodes)
    key = _edge_keys(edges[:, 0], edges[:, 1], nn)
    order = np.lexsort((parent, kind_rank[seg_line[parent]], key))
    key, edges, parent = key[order], edges[order], parent[order]
    first = np.r_[True, key[1:] != key[:-1]]
    key, edges, parent = key[first], edges[first], parent[first]
    ekind = np.array([lines[seg_line[q]].kind for q in parent])
    outline = ekind == "outline"

    # pass 1: which regions are paper
    t1 = _triangulate(nodes, edges, np.arange(len(edges)) + 2, "pcnQ", source)
    tri1, nb1 = t1["triangles"].astype(np.int64), t1["neighbors"].astype(np.int64)
    v1 = t1["vertices"]
    if len(v1) != nn:  # Triangle split a segment: noding missed a crossing
        probs.add(f"the drawing has {len(v1) - nn} crossing(s) the noding missed", fatal=False)
    # edge of each (triangle, side) -> noded edge index, via the sorted keys of pass-1
    # segments (Triangle may have split some; they keep their marker)
    s1, m1 = t1["segments"].astype(np.int64), t1["segment_markers"].ravel().astype(np.int64) - 2
    k1 = _edge_keys(s1[:, 0], s1[:, 1], len(v1))
    o1 = np.argsort(k1)
    k1, m1 = k1[o1], m1[o1]
    m = len(tri1)
    ea, eb = _tri_edges(tri1)
    owner = np.tile(np.arange(m), 3)
    other = nb1.T.ravel()
    eidx = _lookup(k1, m1, _edge_keys(ea, eb, len(v1)))
    is_out = (eidx >= 0) & np.where(eidx >= 0, outline[np.maximum(eidx, 0)], False)
    inner = other >= 0
    join = inner & ~is_out
    region = _components(m, np.stack([owner[join], other[join]], 1))
    nreg = int(region.max()) + 1
    outside = nreg  # a virtual region beyond the convex hull
    ra = region[owner]
    rb = np.where(inner, region[np.maximum(other, 0)], outside)
    # parity by a breadth-first walk over the region graph: +1 across an outline
    rel = (ra != rb)
    pa, pb, toggle = ra[rel], rb[rel], is_out[rel].astype(np.int64)
    parity = _parity(nreg + 1, pa, pb, toggle, outside)
    if parity is None:
        bad = np.flatnonzero(rel & is_out)[0]
        x = 0.5 * (v1[ea[bad]] + v1[eb[bad]])
        q = eidx[bad]
        # usually an outline with a gap: inside and outside are one region
        gap = _open_outline(lines, nodes, edges, parent, seg_line, outline)
        if gap:
            probs.add(gap)
        else:
            li = int(seg_line[parent[q]])
            probs.add(f"cannot tell paper from background near {_fmt(x)}: outlines touch "
                      f"along an edge (outline {_name(lines[li], li)})")
        parity = _parity(nreg + 1, pa, pb, toggle, outside, force=True)
    paper_reg = parity[:nreg] == 1
    if not paper_reg.any():
        what = _open_outline(lines, nodes, edges, parent, seg_line, outline) or \
            "no closed outline encloses any paper"
        raise PatternError(f"{source}: {what}; nothing to mesh")
    pts1 = v1[tri1]
    area1 = 0.5 * np.abs((pts1[:, 1, 0] - pts1[:, 0, 0]) * (pts1[:, 2, 1] - pts1[:, 0, 1])
                         - (pts1[:, 1, 1] - pts1[:, 0, 1]) * (pts1[:, 2, 0] - pts1[:, 0, 0]))
    area = math.sqrt(3.0) / 4.0 * spacing ** 2
    paper_tri = paper_reg[region]  # (M1,) pass-1 triangles that are paper
    tab_faces = []
    if cut_tabs:
        tab_faces = _tabs(tri1, owner, other, eidx, ekind, paper_tri, v1, area1,
                          seg_line[parent])
        for face in tab_faces:
            paper_tri = paper_tri & ~face
        if tab_faces:
            probs.add(f"cut off {len(tab_faces)} glue tab(s): their fold lines are outline now",
                      fatal=False)
    paper_area = float(area1[paper_tri].sum())
    if paper_area / area > MAX_TRIANGLES:
        raise PatternError(f"{source}: spacing {spacing:g} would make about "
                           f"{paper_area / area:.3g} triangles (more than {MAX_TRIANGLES:g}); "
                           "give a larger spacing")
    # sides of every noded edge
    ne = len(edges)
    left = np.zeros(ne, np.int64)  # number of paper sides
    on = eidx >= 0
    np.add.at(left, eidx[on], paper_tri[owner[on]].astype(np.int64))
    drawn_left = np.zeros(ne, np.int64)  # the same before tabs were cut off
    np.add.at(drawn_left, eidx[on], paper_reg[region[owner[on]]].astype(np.int64))
    # an outline edge with paper on one side is boundary, with paper on both a slit
    # (an open outline drawn inside a piece cuts it), with paper on neither it is loose
    paper_sides = left
    keep = paper_sides == 2
    # one paper side: the outline, or the hinge of a glue tab that was cut off
    edge_of_paper = paper_sides == 1
    keep |= edge_of_paper
    role = np.where(edge_of_paper, "boundary",
                    np.where(np.isin(ekind, ["outline", "cut"]), "slit", ekind)).astype(object)
    role[~keep] = ""
    loose = outline & (drawn_left == 0)
    if loose.any():
        deg_o = np.bincount(edges[outline].ravel(), minlength=nn)
        for li in dict.fromkeys(seg_line[parent[loose]].tolist()):
            mine = np.unique(edges[loose & (seg_line[parent] == li)])
            ends = [v for v in mine if deg_o[v] == 1]
            where = f" (loose end at {_fmt(nodes[ends[0]])})" if ends else ""
            probs.add(f"outline {_name(lines[li], li)} does not close{where}")
    dropped = sorted({int(seg_line[parent[q]]) for q in range(ne)
                      if not keep[q] and ekind[q] != "outline"})
    kept_lines = {int(seg_line[parent[q]]) for q in np.flatnonzero(keep)}
    for li in dropped:
        if li not in kept_lines:
            probs.add(f"{lines[li].kind} line {_name(lines[li], li)} lies outside the paper "
                      "(ignored)", fatal=False)
    # dangling fold lines: a crease end that meets nothing else inside the paper.  Drawn
    # crease patterns often miss a junction by a hair (or carry a stub): a stub, the
    # crease from a free end to its first junction, no longer than JOIN x diagonal, is
    # left out (it cannot fold: the paper on both its sides is one face); another end
    # within JOIN x diagonal of another line is only reported; farther away it is an error
    keep = _drop_stubs(keep, edges, nodes, ekind, seg_line[parent], lines, JOIN * size, probs)
    ke = edges[keep]
    deg = np.bincount(ke.ravel(), minlength=nn)
    crease_e = np.flatnonzero(keep & np.isin(ekind, CREASE_KINDS))
    for q in crease_e:
        for v in edges[q]:
            if deg[v] != 1:
                continue
            li = int(seg_line[parent[q]])
            others = ke[(seg_line[parent[keep]] != li)]
            gap = _point_segments_distance(nodes[v], nodes[others[:, 0]], nodes[others[:, 1]])
            msg = (f"fold line {_name(lines[li], li)} ends inside the paper at "
                   f"{_fmt(nodes[v])}")
            if gap <= JOIN * size:
                probs.add(f"{msg}, {gap:.3g} from the nearest line (kept as drawn)",
                          fatal=False)
            else:
                probs.add(f"{msg} (a crease must end on the outline, a cut or another "
                          "crease)")
    # pass 2: quality mesh of the kept edges, split to the spacing first
    kq = np.flatnonzero(keep)
    verts = [nodes]
    seg2, mark2 = [], []
    nxt = nn
    for q in kq:
        a, b = edges[q]
        ln = np.linalg.norm(nodes[b] - nodes[a])
        k = max(int(math.ceil(ln / spacing - 1e-9)), 1)
        if k == 1:
            seg2.append((a, b))
        else:
            t = np.arange(1, k)[:, None] / k
            verts.append(nodes[a] + t * (nodes[b] - nodes[a]))
            chain = [a] + list(range(nxt, nxt + k - 1)) + [b]
            nxt += k - 1
            seg2 += list(zip(chain[:-1], chain[1:], strict=True))
        mark2 += [q] * k
    verts = np.concatenate(verts)
    seg2 = np.array(seg2, np.int64).reshape(-1, 2)
    mark2 = np.array(mark2, np.int64)
    # a hole point inside every enclosed background region: the incentre of its pass-1
    # triangle with the largest inscribed circle (a centroid of a sliver can sit on a
    # segment, and Triangle then eats the wrong side).  Background that reaches the
    # convex hull needs none: Triangle eats it from the hull inwards.
    la = np.linalg.norm(pts1[:, 1] - pts1[:, 2], axis=1)
    lb = np.linalg.norm(pts1[:, 2] - pts1[:, 0], axis=1)
    lc = np.linalg.norm(pts1[:, 0] - pts1[:, 1], axis=1)
    perim = np.maximum(la + lb + lc, 1e-300)
    inradius = 2.0 * area1 / perim
    incentre = (la[:, None] * pts1[:, 0] + lb[:, None] * pts1[:, 1]
                + lc[:, None] * pts1[:, 2]) / perim[:, None]
    holes = []
    hole_regions = 0
    touches_out = np.zeros(nreg, bool)
    touches_out[ra[(rb == outside) & ~is_out]] = True
    for r in np.flatnonzero(~paper_reg & ~touches_out):
        sel = np.flatnonzero(region == r)
        holes.append(incentre[sel[np.argmax(inradius[sel])]])
        hole_regions += 1
    for face in tab_faces:
        sel = np.flatnonzero(face)
        holes.append(incentre[sel[np.argmax(inradius[sel])]])
    # Triangle adds at most `cap` points: lines closer than the spacing need triangles
    # as small as their distance between them, which the area estimate above does not
    # see (20,000 lines 0.004 apart across an 80 x 80 square: hundreds of millions)
    cap = int(MAX_TRIANGLES // 2)
    # the switches positional: Triangle reads a number's digits and points only, so
    # 'a6.2e-05' bounds the area by 6.2 (a unit square at spacing 0.012 had 1,366
    # vertices, at 0.02 13,005)
    bound = np.format_float_positional(area, precision=17, unique=True, trim="-")
    angle = np.format_float_positional(min_angle, precision=17, unique=True, trim="-")
    t2 = _triangulate(verts, seg2, mark2 + 2, f"pq{angle}a{bound}S{cap}Q", source, holes)
    v2, tri2 = t2["vertices"], t2["triangles"].astype(np.int64)
    if len(v2) - len(verts) >= cap or len(tri2) > MAX_TRIANGLES:
        raise PatternError(f"{source}: {_closest_lines(v2, tri2)}: the mesh would need more "
                           f"than {MAX_TRIANGLES:g} triangles (a quality mesh has triangles "
                           "no larger than the distance between lines); draw fewer lines "
                           "there or move them apart")
    s2 = t2["segments"].astype(np.int64)
    sm2 = t2["segment_markers"].ravel().astype(np.int64) - 2
    n2 = len(v2)
    k2 = _edge_keys(s2[:, 0], s2[:, 1], n2)
    o2 = np.argsort(k2)
    k2, sm2 = k2[o2], sm2[o2]
    # the noded edge of every triangle side
    ea2, eb2 = _tri_edges(tri2)
    side_edge = _lookup(k2, sm2, _edge_keys(ea2, eb2, n2))
    role_arr = np.array(list(role) + [""], dtype=object)
    side_role = role_arr[np.where(side_edge >= 0, side_edge, -1)]
    is_slit = (side_role == "slit").reshape(3, -1).T  # (M, 3) side k opposite corner k
    tri2, origin = _split_fans(tri2, is_slit)
    rest = v2[origin]
    tri_sides = side_edge.reshape(3, -1).T  # (M, 3), unchanged by relabelling
    # compact: drop vertices no triangle uses (Triangle keeps duplicates unused)
    used = np.unique(tri2)
    remap = np.full(len(rest), -1, np.int64)
    remap[used] = np.arange(len(used))
    tri2, rest = remap[tri2], rest[used]
    if page is None:
        lo, hi = rest.min(0), rest.max(0)
    else:
        lo, hi = np.array(page[:2], float), np.array(page[2:], float)
    span = np.where(hi - lo > 0, hi - lo, 1.0)
    uv = (rest - lo) / span
    pattern = Pattern.from_arrays(rest, tri2, uv, source=source)
    tri = pattern.triangles
    # from_arrays may flip windings: recompute the side -> noded edge map per triangle
    flipped = ~np.all(tri == tri2, axis=1)
    sides_now = tri_sides.copy()
    # flipping corners 1 and 2 swaps sides 1 and 2 (side k is opposite corner k)
    sides_now[flipped] = tri_sides[flipped][:, [0, 2, 1]]
    a3, b3 = tri[:, [1, 2, 0]], tri[:, [2, 0, 1]]
    flat_a, flat_b, flat_s = a3.ravel(), b3.ravel(), sides_now.ravel()
    # creases: one row per mesh edge on a crease line
    crease_role = np.isin(role_arr[np.where(flat_s >= 0, flat_s, -1)], CREASE_KINDS)
    ck = np.unique(np.stack([np.minimum(flat_a, flat_b)[crease_role],
                             np.maximum(flat_a, flat_b)[crease_role],
                             flat_s[crease_role]], 1), axis=0)
    cl = seg_line[parent[ck[:, 2]]] if len(ck) else np.zeros(0, np.int64)
    crease_lines = sorted({int(x) for x in cl})
    line_pos = {li: k for k, li in enumerate(crease_lines)}
    creases = Creases(
        edges=ck[:, :2] if len(ck) else np.zeros((0, 2), np.int64),
        assignment=np.array([lines[li].kind for li in cl], "<U1"),
        angle=np.array([_crease_angle(lines[li]) for li in cl], np.float64),
        line=np.array([line_pos[int(li)] for li in cl], np.int64),
        line_names=tuple(_name(lines[li], li) for li in crease_lines))
    if flat_faces:
        # facet lines (Origami Simulator's yellow: "tries to stay flat") are held too
        facet = role_arr[np.where(flat_s >= 0, flat_s, -1)] == "facet"
        creases = _hold_faces_flat(creases, flat_a, flat_b, np.where(facet, -1, flat_s),
                                   len(rest))
    # boundary edges, directed with the paper on the left (triangles are CCW)
    dk = _edge_keys(flat_a, flat_b, len(rest))
    _, inv, cnt = np.unique(dk, return_inverse=True, return_counts=True)
    bsel = cnt[inv.ravel()] == 1
    boundary = np.stack([flat_a[bsel], flat_b[bsel]], 1)
    bq = flat_s[bsel]
    edge_line = np.where(bq >= 0, seg_line[parent[np.maximum(bq, 0)]], -1)
    edge_seg = np.where(bq >= 0, seg_index[parent[np.maximum(bq, 0)]], -1)
    pieces = int(_components(len(tri), _adjacent_triangles(tri)).max()) + 1
    slit_lines = sorted({int(seg_line[parent[q]]) for q in kq if role[q] == "slit"})
    facet_lines = sorted({int(seg_line[parent[q]]) for q in kq if role[q] == "facet"})
    pattern = dataclasses.replace(pattern, creases=creases, units=units)
    pr, pt = pattern.rest, pattern.triangles
    shortest = float(np.min(np.linalg.norm(pr[pt] - pr[np.roll(pt, 1, axis=1)], axis=2))) \
        if len(pt) else 0.0
    if shortest < TINY_FRACTION * spacing:
        msg = _small_angle_message(nodes, edges, parent, seg_line, lines)
        if msg:
            probs.add(f"{msg}: near them the mesh grades down to edges of {shortest:.3g} (spacing "
                      f"{spacing:.3g}; leave one line out, e.g. Origami Simulator's undriven "
                      'lines with colours {"undriven": null}, or redraw it)', fatal=False)
    return Layout(pattern, lines, probs.messages, pieces, hole_regions, slit_lines,
                  crease_lines, facet_lines, boundary, edge_line, edge_seg)


def _small_angle_message(nodes, edges, parent, seg_line, lines) -> str:
    """"lines A and B meet at a degrees at (x, y) (n places under SMALL_ANGLE)" for the
    smallest angle between two noded edges at a node, or "" when none is that small."""
    d = nodes[edges[:, 1]] - nodes[edges[:, 0]]
    at = np.r_[edges[:, 0], edges[:, 1]]
    q = np.r_[parent, parent]
    ang = np.arctan2(*np.r_[d, -d].T[::-1])
    order = np.lexsort((ang, at))
    at, q, ang = at[order], q[order], ang[order]
    # the gap from each direction to the next about its node (the last wraps to the first)
    nxt = np.arange(len(at)) + 1
    last = np.r_[at[1:] != at[:-1], True]
    start = np.flatnonzero(np.r_[True, at[1:] != at[:-1]])
    nxt[last] = start
    gap = np.degrees(np.mod(ang[nxt] - ang, 2 * np.pi))
    gap[nxt == np.arange(len(at))] = 360.0  # a node with one edge
    small = gap < SMALL_ANGLE
    if not small.any():
        return ""
    k = int(np.argmin(gap))
    la, lb = int(seg_line[q[k]]), int(seg_line[q[nxt[k]]])
    return (f"lines {_name(lines[la], la)} and {_name(lines[lb], lb)} meet at "
            f"{gap[k]:.2g} degrees at {_fmt(nodes[at[k]])} "
            f"({len(np.unique(at[small]))} place(s) under {SMALL_ANGLE:g} degrees)")


def _open_outline(lines, nodes, edges, parent, seg_line, outline) -> str:
    """A message naming the first outline line with a loose end (an end that meets no
    other outline), or "" when every outline closes."""
    deg = np.bincount(edges[outline].ravel(), minlength=len(nodes))
    for q in np.flatnonzero(outline):
        ends = edges[q][deg[edges[q]] == 1]
        if ends.size:
            li = int(seg_line[parent[q]])
            return (f"outline {_name(lines[li], li)} does not close (loose end at "
                    f"{_fmt(nodes[ends[0]])})")
    return ""


#: a glue tab is at most this deep (distance from its fold line over the fold's length)
TAB_DEPTH = 0.5


def _tabs(tri, owner, other, eidx, ekind, paper_tri, v, area, edge_line) -> list[np.ndarray]:
    """Glue tabs of the pass-1 triangulation: faces of the paper (triangles joined across
    sides that are no outline, cut or crease) bounded by outline and by one straight fold
    line only, that fold line shared with one bigger face, and shallow: no point of the
    tab farther from the fold than TAB_DEPTH x its length.  Returns one (M,) bool mask per
    tab."""
    crease_kinds = np.isin(ekind, CREASE_KINDS)
    marked = eidx >= 0
    splits = marked & np.where(marked, np.isin(ekind[np.maximum(eidx, 0)],
                                               ["outline", "cut", *CREASE_KINDS]), False)
    inner = other >= 0
    both = inner & paper_tri[owner] & np.where(inner, paper_tri[np.maximum(other, 0)], False)
    join = both & ~splits
    face = _components(len(tri), np.stack([owner[join], other[join]], 1))
    face = np.where(paper_tri, face, -1)
    fold_side = both & marked & np.where(marked, crease_kinds[np.maximum(eidx, 0)], False)
    fold_side &= face[owner] != face[np.maximum(other, 0)]
    faces_area = np.bincount(face[paper_tri], weights=area[paper_tri])
    hinges: dict[int, set] = {}
    partner: dict[int, set] = {}
    for t, o, q in zip(owner[fold_side], other[fold_side], eidx[fold_side], strict=True):
        hinges.setdefault(int(face[t]), set()).add(int(edge_line[q]))
        partner.setdefault(int(face[t]), set()).add(int(face[o]))
    out = []
    a_loc, b_loc = np.array([1, 2, 0]), np.array([2, 0, 1])
    for f, lines_f in hinges.items():
        if len(lines_f) != 1 or len(partner[f]) != 1:
            continue
        (g,) = partner[f]
        if faces_area[g] <= faces_area[f]:
            continue
        # the hinge: the fold sides of this face, as one straight segment
        sel = fold_side & (face[owner] == f)
        k, t = np.divmod(np.flatnonzero(sel), len(tri))
        ends = np.concatenate([v[tri[t, a_loc[k]]], v[tri[t, b_loc[k]]]])
        d = ends - ends.mean(0)
        direction = np.linalg.svd(d, full_matrices=False)[2][0]
        along = d @ direction
        length = float(np.ptp(along))
        if length <= 0 or np.abs(d @ np.array([-direction[1], direction[0]])).max() > \
                1e-9 * length:
            continue  # a bent fold: not a tab's hinge
        mask = face == f
        pts = v[tri[mask]].reshape(-1, 2) - ends.mean(0)
        depth = np.abs(pts @ np.array([-direction[1], direction[0]])).max()
        if depth <= TAB_DEPTH * length:
            out.append(mask)
    return out


def _drop_stubs(keep: np.ndarray, edges: np.ndarray, nodes: np.ndarray, ekind: np.ndarray,
                line_of: np.ndarray, lines: list, longest: float, probs) -> np.ndarray:
    """``keep`` less every stub: the crease edges of one drawn line from a free end (a
    node no other kept edge meets) along that line to the first node where other edges
    meet, at most ``longest`` long; each stub noted.  Origami Simulator's housePopup.svg
    has a 4.9 px valley line out of a junction beside a facet line: kept, the fold named
    it as the crease furthest from its target (0 degrees against 90), and no other
    crease was more than 0.03 degrees off."""
    crease = keep & np.isin(ekind, CREASE_KINDS)
    if not crease.any():
        return keep
    deg = np.bincount(edges[keep].ravel(), minlength=len(nodes))
    crease_deg = np.bincount(edges[crease].ravel(), minlength=len(nodes))
    inc = [[] for _ in range(len(nodes))]  # kept crease edges at each node
    for q in np.flatnonzero(crease):
        inc[edges[q, 0]].append(q)
        inc[edges[q, 1]].append(q)
    drop = np.zeros_like(keep)
    for start in np.flatnonzero((deg == 1) & (crease_deg == 1)):
        chain, v, q = [], int(start), inc[start][0]
        length = 0.0
        while True:
            chain.append(q)
            w = int(edges[q, 0] + edges[q, 1] - v)
            length += float(np.linalg.norm(nodes[w] - nodes[v]))
            nxt = [r for r in inc[w] if r != q and line_of[r] == line_of[q]]
            if deg[w] != 2 or len(nxt) != 1 or length > longest:
                break
            v, q = w, nxt[0]
        if length <= longest and not drop[chain].any():
            drop[chain] = True
            li = int(line_of[chain[0]])
            probs.add(f"fold line {_name(lines[li], li)} is a stub of {length:.3g} with a free "
                      f"end at {_fmt(nodes[start])} (left out)", fatal=False)
    return keep & ~drop


def _point_segments_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from a point (2,) to the nearest of the segments a-b ((S, 2) each)."""
    if not len(a):
        return math.inf
    d = b - a
    t = np.clip(((p - a) * d).sum(1) / np.maximum((d ** 2).sum(1), 1e-300), 0.0, 1.0)
    return float(np.linalg.norm(a + t[:, None] * d - p, axis=1).min())


def _hold_faces_flat(creases: Creases, a, b, side_edge, n) -> Creases:
    """``creases`` plus a 0-degree crease on every interior mesh edge that lies on no
    drawn line (a, b: (3M,) the triangle sides' vertices; side_edge: their noded edge,
    -1 for none or a facet line)."""
    key = _edge_keys(a, b, n)
    _, first, inv, cnt = np.unique(key, return_index=True, return_inverse=True,
                                   return_counts=True)
    inner_free = (cnt == 2) & (side_edge[first] < 0)
    return creases.with_held_flat(
        np.sort(np.stack([a[first][inner_free], b[first][inner_free]], 1), axis=1))


def _crease_angle(line: Line) -> float:
    if line.kind == "F":
        return float("nan")
    if not math.isnan(line.angle):
        return float(line.angle)
    return {"M": -180.0, "V": 180.0, "U": 180.0}[line.kind]


def _parity(n, pa, pb, toggle, root, force=False):
    """2-colour the region graph (edges pa-pb, toggle 1 = different colours); None on a
    conflict (unless force: then the first colour found wins)."""
    from collections import deque

    adj: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for a, b, t in zip(pa.tolist(), pb.tolist(), toggle.tolist(), strict=True):
        adj[a].append((b, t))
        adj[b].append((a, t))
    col = np.full(n, -1, np.int64)
    col[root] = 0
    todo = deque([root])
    while todo:
        a = todo.popleft()
        for b, t in adj[a]:
            c = col[a] ^ t
            if col[b] < 0:
                col[b] = c
                todo.append(b)
            elif col[b] != c and not force:
                return None
    col[col < 0] = 0
    return col


def _adjacent_triangles(tri: np.ndarray) -> np.ndarray:
    m = len(tri)
    a, b = tri[:, [0, 1, 2]].ravel(), tri[:, [1, 2, 0]].ravel()
    key = _edge_keys(a, b, int(tri.max()) + 1)
    owner = np.repeat(np.arange(m), 3)
    o = np.argsort(key, kind="stable")
    ks = key[o]
    same = np.flatnonzero(ks[1:] == ks[:-1])
    return np.stack([owner[o[same]], owner[o[same + 1]]], 1)


def _split_fans(tri: np.ndarray, cut: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Give each fan of triangles around a vertex (joined across sides that are not
    cut) its own copy of the vertex.  Pieces that touch at a corner (a bow-tie) come
    apart there too.

    Args:
        tri: (M, 3) int64 triangles.
        cut: (M, 3) bool, side k of triangle t (opposite corner k) is a cut.

    Returns: (M, 3) int64 renumbered triangles and (N',) int64 the original vertex of
    each new vertex (new vertices keep the order of the originals).
    """
    m = len(tri)
    t = np.arange(m)
    rows, cols = [], []
    # side k joins corners (k+1)%3 and (k+2)%3
    a_loc = np.array([1, 2, 0])
    b_loc = np.array([2, 0, 1])
    va = tri[:, a_loc].T.ravel()  # (3M,) side-major
    vb = tri[:, b_loc].T.ravel()
    ca = (3 * t[None, :] + a_loc[:, None]).ravel()
    cb = (3 * t[None, :] + b_loc[:, None]).ravel()
    iscut = cut.T.ravel()
    key = _edge_keys(va, vb, int(tri.max()) + 1)
    o = np.argsort(key, kind="stable")
    ks = key[o]
    same = np.flatnonzero(ks[1:] == ks[:-1])
    p, q = o[same], o[same + 1]
    ok = ~(iscut[p] | iscut[q])
    p, q = p[ok], q[ok]
    # the shared edge is traversed in opposite directions: va[p] == vb[q]
    aligned = va[p] == va[q]
    rows = np.concatenate([ca[p], cb[p]])
    cols = np.concatenate([np.where(aligned, ca[q], cb[q]), np.where(aligned, cb[q], ca[q])])
    label = _components(3 * m, np.stack([rows, cols], 1))
    corner_v = tri.ravel()
    pairs, new = np.unique(np.stack([corner_v, label], 1), axis=0, return_inverse=True)
    return new.reshape(m, 3).astype(np.int64), pairs[:, 0].astype(np.int64)


# ---------------------------------------------------------------------------- simple API


@dataclass
class CreaseLine:
    """A crease polyline for ``triangulate``: points (K, 2), assignment M/V/U/F or
    "facet" (an ordinary mesh line), target angle in degrees (FOLD sign; NaN: +-180)."""

    points: np.ndarray
    assignment: str = "U"
    angle: float = float("nan")
    name: str = ""


def triangulate(pieces, holes=(), slits=(), creases=(), spacing: float | None = None,
                min_angle: float = MIN_ANGLE, units: str = "", source: str = "<triangulate>",
                snap: float | None = None) -> Pattern:
    """Quality-mesh pieces (closed outer polygons (K, 2)) with holes (closed polygons),
    slits (open polylines cut into a piece) and crease polylines (``CreaseLine`` or
    (points, assignment[, angle]) tuples) that become mesh edges exactly."""
    lines = [Line(p, "outline", True, name=f"piece {i}") for i, p in enumerate(pieces)]
    lines += [Line(h, "outline", True, name=f"hole {i}") for i, h in enumerate(holes)]
    lines += [Line(s, "cut", False, name=f"slit {i}") for i, s in enumerate(slits)]
    for i, c in enumerate(creases):
        if not isinstance(c, CreaseLine):
            c = CreaseLine(*c)
        kind = "facet" if c.assignment == "facet" else c.assignment
        lines.append(Line(c.points, kind, False, c.angle, c.name or f"crease {i}"))
    layout = mesh_lines(lines, spacing, min_angle, snap, source, units)
    if layout.pieces < len(pieces) or layout.holes != len(holes):
        raise PatternError(f"{source}: overlapping pieces: {len(pieces)} pieces and "
                           f"{len(holes)} holes given, the outlines enclose "
                           f"{layout.pieces} pieces and {layout.holes} holes")
    return layout.pattern


__all__ = ["CreaseLine", "Layout", "Line", "Seam", "mesh_lines", "triangulate"]

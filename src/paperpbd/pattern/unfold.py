"""Unfold a closed polyhedral model into a printable net: pieces, creases and seams.

``unfold_mesh(points, faces)`` cuts a closed, consistently oriented triangle or polygon
mesh along a spanning forest of its faces and lays every face flat:

* faces are the model's polygons, fan-triangulated; a polygon's own diagonals are
  never cut and are flat (fold angle 0): they are listed in ``Net.flat_edges``, not
  as creases.  A polygon must be planar and convex (its fan triangles all face the
  same way); otherwise its triangles are unfolded as separate faces.
* the tree grows like Prim's algorithm from the largest face, always joining next the
  face across the LONGEST edge still on the frontier (ties: the oldest frontier edge,
  so the tree is breadth-first among equal edges): long folds, short cuts.
* a face is unfolded across its tree edge by the rigid motion that keeps its 3D edge
  lengths; a face whose flat image would overlap a face already laid in the piece
  (2D separating-axis test, touching allowed) is not joined there; when the frontier
  is empty a new piece starts from the largest face left.
* pieces are packed in rows side by side with a gap, without overlap.

The model's faces are oriented outwards (the mesh is flipped when its signed volume
is negative), so the printed side (+z of the counter-clockwise net) ends up outside;
a convex edge is therefore a mountain fold (negative angle in FOLD's convention).

Output (``Net``): the net as a Pattern whose ``creases`` are the tree edges between
faces (target = the model's signed fold angle, 'M' or 'V') and whose ``seams`` are
the cut edges, one Seam per cut edge, ``Seam(a=[p, q], b=[r, s])`` with p and r copies
of the same model vertex; plus ``model_vertex`` (net vertex -> model vertex).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from paperpbd.errors import PatternError
from paperpbd.pattern.marks import Creases, Seam
from paperpbd.pattern.pattern import Pattern

#: overlap tolerance, relative to the mean edge length (touching faces do not overlap)
OVERLAP_TOLERANCE = 1e-9
#: gap between packed pieces, relative to the mean edge length
PIECE_GAP = 0.5
#: a polygon whose fan triangles' normals all lie within this angle (degrees) is planar,
#: and a tree fold between faces that meet at less than this is flat (angle 0): model
#: files round their coordinates, and a cube 3.7 cm across written with 6 decimals (an
#: OBJ exporter's default, in metres) had its quads' diagonals fold by up to 0.003
#: degrees, so no quad was planar: each was unfolded as two triangles whose diagonal
#: was a mountain or valley crease.  Paper does not hold a fold this small
FLAT_DEGREES = 0.1


@dataclass(frozen=True, eq=False)
class Net:
    """A model cut and laid flat.

    Attributes:
        pattern: the net (rest (N, 2), triangles (T, 3) CCW, creases, seams).
        model_vertex: (N,) int64 model vertex of each net vertex.
        triangle_face: (T,) int64 model face (polygon) of each net triangle.
        piece: (T,) int64 piece of each net triangle (0 .. n_pieces - 1).
        triangle_unit: (T,) int64 node of the spanning tree each net triangle belongs to:
            its planar polygon, or itself for a triangle of a non-planar polygon.
        flat_edges: (F, 2) int64 net edges inside a model polygon (flat, not creases).
        model_points: (V, 3) float64 model vertices (after orienting outwards).
        model_triangles: (T, 3) int64 model triangles, row t is net triangle t's.
    """

    pattern: Pattern
    model_vertex: np.ndarray
    triangle_face: np.ndarray
    piece: np.ndarray
    triangle_unit: np.ndarray
    flat_edges: np.ndarray
    model_points: np.ndarray
    model_triangles: np.ndarray

    @property
    def n_pieces(self) -> int:
        return int(self.piece.max()) + 1 if self.piece.size else 0


def read_model(path: str | Path) -> tuple[np.ndarray, list[np.ndarray]]:
    """(points (V, 3) float64, faces: list of (n_f,) int64 polygons) of any meshio file."""
    from paperpbd.pattern.io import read_meshio

    path = Path(path)
    if not path.exists():
        raise PatternError(f"{path}: no such file")
    mesh = read_meshio(path)
    faces = []
    for block in mesh.cells:
        if block.type in ("triangle", "quad") or block.type.startswith("polygon"):
            faces.extend(np.asarray(f, np.int64) for f in block.data)
    if not faces:
        raise PatternError(f"{path}: the model has no faces (cells: "
                           f"{', '.join(sorted({c.type for c in mesh.cells})) or 'none'})")
    points = np.asarray(mesh.points, np.float64)
    if points.shape[1] == 2:
        raise PatternError(f"{path}: the model is 2D; unfold needs a closed 3D surface")
    points = points[:, :3]
    # exporters split vertices at UV or normal seams: merge coincident ones (1e-12 of the
    # model size) so that the surface is closed
    size = float(np.linalg.norm(np.ptp(points, axis=0))) or 1.0
    _, first, inverse = np.unique(np.round(points / (1e-12 * size)), axis=0,
                                  return_index=True, return_inverse=True)
    if len(first) < len(points):
        keep = np.sort(first)
        new_id = np.empty(len(first), np.int64)
        new_id[np.argsort(first)] = np.arange(len(first))
        remap = new_id[inverse.ravel()]
        points = points[keep]
        faces = [remap[f] for f in faces]
    return points, faces


def unfold_mesh(points, faces, source: str = "<model>") -> Net:
    """Cut a closed mesh into a net (module docstring).

    points: (V, 3) float64; faces: (F, n) int array or a list of polygons (vertex ids,
    counter-clockwise seen from one side, consistently over the mesh).
    """
    points = np.asarray(points, np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or not np.isfinite(points).all():
        raise PatternError(f"{source}: model points must be finite V x 3")
    polys = [np.asarray(f, np.int64).ravel() for f in faces]
    tri, tri_face, flat_pairs = _triangulate(points, polys, source)
    tri = _orient_outwards(points, tri, source)
    units = _units(tri, tri_face, flat_pairs)
    layout = _Layout(points, tri, units, source)
    layout.run()
    return layout.net(tri_face)


# ------------------------------------------------------------------------- model checks


def _triangulate(points, polys, source):
    """Fan triangles (T, 3), their polygon (T,), and which polygons are flat units."""
    tri, owner, flat = [], [], []
    size = float(np.linalg.norm(np.ptp(points, axis=0))) or 1.0
    for f, poly in enumerate(polys):
        if len(poly) < 3:
            raise PatternError(f"{source}: face {f} has {len(poly)} vertices; a face needs 3")
        if len(np.unique(poly)) != len(poly):
            raise PatternError(f"{source}: face {f} repeats a vertex ({poly.tolist()})")
        if poly.min() < 0 or poly.max() >= len(points):
            raise PatternError(f"{source}: face {f} refers to a vertex outside "
                               f"0..{len(points) - 1}")
        fan = [[poly[0], poly[k], poly[k + 1]] for k in range(1, len(poly) - 1)]
        n = np.cross(points[[t[1] for t in fan]] - points[[t[0] for t in fan]],
                     points[[t[2] for t in fan]] - points[[t[0] for t in fan]])
        area2 = np.linalg.norm(n, axis=1)
        if not (area2 > 1e-14 * size * size).all():
            raise PatternError(f"{source}: face {f} has a zero-area triangle in its fan "
                               f"({poly.tolist()})")
        unit = n / area2[:, None]
        cos = unit @ unit[0]
        if (cos < -1 + 1e-9).any():  # a fan triangle turned over: the polygon is not convex
            raise PatternError(f"{source}: face {f} is not convex (its fan triangulation "
                               "folds over itself); triangulate it first")
        planar = bool((cos > np.cos(np.radians(FLAT_DEGREES))).all())
        tri.extend(fan)
        owner.extend([f] * len(fan))
        flat.append(planar)
    return np.asarray(tri, np.int64), np.asarray(owner, np.int64), np.asarray(flat, bool)


def _edge_table(tri):
    """Directed half-edges: key -> (triangle, corner) and the undirected edge list."""
    half = {}
    for t, (a, b, c) in enumerate(tri.tolist()):
        for u, v in ((a, b), (b, c), (c, a)):
            if (u, v) in half:
                raise PatternError(f"edge {u}-{v} is used twice in the same direction "
                                   "(faces inconsistently oriented, or the edge is "
                                   "non-manifold)")
            half[(u, v)] = t
    return half


def _orient_outwards(points, tri, source):
    try:
        half = _edge_table(tri)
    except PatternError as exc:
        raise PatternError(f"{source}: {exc}") from None
    for (u, v) in half:
        if (v, u) not in half:
            raise PatternError(f"{source}: edge {u}-{v} has a face on one side only; "
                               "unfold needs a closed surface")
    p = points[tri]
    volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0
    if volume < 0:  # faces wound inwards: turn them so that the printed side is outside
        tri = tri[:, [0, 2, 1]].copy()
    return tri


def _units(tri, tri_face, flat_pairs):
    """Faces of the spanning tree: each planar polygon's fan, or a single triangle."""
    unit = -np.ones(len(tri), np.int64)
    n = 0
    for t in range(len(tri)):
        if unit[t] >= 0:
            continue
        if flat_pairs[tri_face[t]]:
            unit[tri_face == tri_face[t]] = n
        else:
            unit[t] = n
        n += 1
    return unit


# ------------------------------------------------------------------------- 2D geometry


def triangles_overlap(a: np.ndarray, b: np.ndarray, eps: float) -> np.ndarray:
    """(A, B) bool: do the interiors of 2D triangles a (A, 3, 2) and b (B, 3, 2) overlap
    by more than ``eps``?  Separating-axis test on the 6 edge normals (touching along
    an edge or at a vertex is no overlap)."""
    a = np.asarray(a, np.float64)[:, None]  # (A, 1, 3, 2)
    b = np.asarray(b, np.float64)[None]     # (1, B, 3, 2)
    overlap = np.ones((a.shape[0], b.shape[1]), bool)
    for tri_set in (a, b):
        for k in range(3):
            d = tri_set[..., (k + 1) % 3, :] - tri_set[..., k, :]
            axis = np.stack([-d[..., 1], d[..., 0]], axis=-1)
            axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
            pa = np.einsum("...vd,...d->...v", a, axis)
            pb = np.einsum("...vd,...d->...v", b, axis)
            sep = (pa.max(-1) <= pb.min(-1) + eps) | (pb.max(-1) <= pa.min(-1) + eps)
            overlap &= ~sep
    return overlap


class _Layout:
    """The unfolding itself: places units piece by piece (see the module docstring)."""

    def __init__(self, points, tri, unit, source):
        self.points, self.tri, self.unit, self.source = points, tri, unit, source
        self.half = _edge_table(tri)
        e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
        self.mean_edge = float(np.linalg.norm(points[e[:, 0]] - points[e[:, 1]], axis=1).mean())
        self.eps = OVERLAP_TOLERANCE * self.mean_edge
        self.corner_id = -np.ones((len(tri), 3), np.int64)  # net vertex of each corner
        self.corner_xy = np.zeros((len(tri), 3, 2))
        self.piece = -np.ones(len(tri), np.int64)
        self.joined = set()  # undirected model edges (u, v), u < v, that the tree folds
        self.n_net = 0
        self.net_model = []
        self.net_xy = []
        self.tree_edges = []  # (from triangle, to triangle, u, v): u -> v in the first

    # a net vertex per distinct (corner) copy
    def _new_vertex(self, model_v, xy):
        self.net_model.append(int(model_v))
        self.net_xy.append(np.asarray(xy, np.float64))
        self.n_net += 1
        return self.n_net - 1

    def _unit_area(self, u):
        t = self.tri[self.unit == u]
        p = self.points[t]
        return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()

    def _place_triangle(self, t, u, v, pu, pv):
        """2D corners of triangle t given its edge u -> v (in t's winding) at pu, pv."""
        a, b, c = self.tri[t]
        order = [a, b, c]
        k = order.index(u)
        assert order[(k + 1) % 3] == v
        w = order[(k + 2) % 3]
        xu, xv, xw = self.points[[u, v, w]]
        e3 = xv - xu
        e3 /= np.linalg.norm(e3)
        along = float((xw - xu) @ e3)
        height = float(np.linalg.norm((xw - xu) - along * e3))
        e2 = (pv - pu) / np.linalg.norm(pv - pu)
        left = np.array([-e2[1], e2[0]])  # w lies left of u -> v: the triangle is CCW
        pw = pu + along * e2 + height * left
        xy = {u: pu, v: pv, w: pw}
        return np.array([xy[a], xy[b], xy[c]]), w

    def _try_unit(self, unit_id, t0, u, v, pu, pv, iu, iv, piece_tris):
        """Lay unit ``unit_id`` starting from triangle t0 across u -> v; None if it
        would overlap the triangles already placed in the piece."""
        placed = {}
        first, w = self._place_triangle(t0, u, v, pu, pv)
        placed[t0] = (first, {u: iu, v: iv})
        queue = [t0]
        internal = []
        while queue:
            t = queue.pop(0)
            xy_t, ids_t = placed[t]
            corners = self.tri[t].tolist()
            for k in range(3):
                a, b = corners[k], corners[(k + 1) % 3]
                s = self.half[(b, a)]
                if self.unit[s] != unit_id or s in placed:
                    continue
                xy_s, _ = self._place_triangle(s, b, a, xy_t[(k + 1) % 3], xy_t[k])
                placed[s] = (xy_s, {a: ids_t.get(a), b: ids_t.get(b)})
                internal.append((t, s, a, b))
                queue.append(s)
        tris = np.array([placed[t][0] for t in placed])
        if piece_tris:
            others = self.corner_xy[piece_tris]
            lo, hi = tris.reshape(-1, 2).min(0), tris.reshape(-1, 2).max(0)
            near = ((others.max(1) >= lo - self.eps) & (others.min(1) <= hi + self.eps)).all(1)
            if near.any() and triangles_overlap(tris, others[near], self.eps).any():
                return None
        return placed, internal

    def _commit(self, placed, internal, piece):
        # net vertex ids: corners on the tree edge inherit, the others are new; inside a
        # unit the triangles share their internal edges' vertices
        for t, (xy, _) in placed.items():
            self.piece[t] = piece
            self.corner_xy[t] = xy
        order = list(placed)
        for t in order:
            xy, ids = placed[t]
            for k, m in enumerate(self.tri[t].tolist()):
                if ids.get(m) is None:
                    ids[m] = self._new_vertex(m, xy[k])
                self.corner_id[t, k] = ids[m]
            for (t1, s, a, b) in internal:
                if t1 == t:
                    placed[s][1][a] = ids[a]
                    placed[s][1][b] = ids[b]
        for (_, _, a, b) in internal:
            self.joined.add((min(a, b), max(a, b)))

    def run(self):
        n_units = int(self.unit.max()) + 1
        area = np.array([self._unit_area(u) for u in range(n_units)])
        done = np.zeros(n_units, bool)
        piece = 0
        counter = 0
        while not done.all():
            start = int(np.argmax(np.where(done, -np.inf, area)))
            t0 = int(np.flatnonzero(self.unit == start)[0])
            a, b, _ = self.tri[t0]
            la = np.linalg.norm(self.points[b] - self.points[a])
            res = self._try_unit(start, t0, a, b, np.zeros(2), np.array([la, 0.0]), None, None,
                                 [])
            placed, internal = res
            self._commit(placed, internal, piece)
            done[start] = True
            piece_tris = list(placed)
            heap = []
            for t in placed:
                counter = self._push_frontier(heap, t, counter)
            while heap:
                _, _, t_from, k = heapq.heappop(heap)
                corners = self.tri[t_from].tolist()
                u, v = corners[k], corners[(k + 1) % 3]
                s = self.half[(v, u)]
                if done[self.unit[s]]:
                    continue
                kv = (k + 1) % 3
                res = self._try_unit(int(self.unit[s]), s, v, u, self.corner_xy[t_from, kv],
                                     self.corner_xy[t_from, k], self.corner_id[t_from, kv],
                                     self.corner_id[t_from, k], piece_tris)
                if res is None:
                    continue  # it would overlap here: maybe across another edge, or later
                placed, internal = res
                self._commit(placed, internal, piece)
                self.joined.add((min(u, v), max(u, v)))
                self.tree_edges.append((t_from, s, u, v))
                done[self.unit[s]] = True
                piece_tris.extend(placed)
                for t in placed:
                    counter = self._push_frontier(heap, t, counter)
            piece += 1

    def _push_frontier(self, heap, t, counter):
        corners = self.tri[t].tolist()
        for k in range(3):
            u, v = corners[k], corners[(k + 1) % 3]
            s = self.half[(v, u)]
            if self.unit[s] == self.unit[t]:
                continue
            length = float(np.linalg.norm(self.points[v] - self.points[u]))
            heapq.heappush(heap, (-length, counter, t, k))
            counter += 1
        return counter

    def net(self, tri_face) -> Net:
        from paperpbd.core.geometry import fold_angle

        rest = np.array(self.net_xy)
        model_vertex = np.array(self.net_model, np.int64)
        tri_net = self.corner_id.copy()
        piece = self.piece.copy()
        rest = _pack_pieces(rest, tri_net, piece, PIECE_GAP * self.mean_edge)

        # creases: the tree edges between units, with the model's signed fold angle
        hinges_model, edges_net, names = [], [], []
        for (t_from, s, u, v) in self.tree_edges:
            a = self.tri[t_from].tolist()
            w1 = a[(a.index(u) + 2) % 3]
            b = self.tri[s].tolist()
            w2 = b[(b.index(v) + 2) % 3]
            hinges_model.append([u, v, w1, w2])
            ku = a.index(u)
            edges_net.append([self.corner_id[t_from, ku], self.corner_id[t_from, (ku + 1) % 3]])
            names.append(f"model edge {min(u, v)}-{max(u, v)}")
        hinges_model = np.array(hinges_model, np.int64).reshape(-1, 4)
        angle = np.degrees(fold_angle(self.points, hinges_model))
        angle[np.abs(angle) < FLAT_DEGREES] = 0.0  # coplanar faces: flat, not a rounding-noise fold
        assignment = np.where(angle < 0, "M", "V")
        creases = Creases(np.array(edges_net, np.int64).reshape(-1, 2), assignment, angle,
                          np.arange(len(angle)), tuple(names))

        # seams: every model edge the tree does not fold and no polygon holds flat
        seams, flat = [], []
        for (u, v), t in sorted(self.half.items()):
            if u > v:
                continue
            s = self.half[(v, u)]
            ku, kv = self.tri[t].tolist().index(u), self.tri[t].tolist().index(v)
            ru, rv = self.tri[s].tolist().index(u), self.tri[s].tolist().index(v)
            if self.unit[t] == self.unit[s]:
                flat.append([self.corner_id[t, ku], self.corner_id[t, kv]])
                continue
            if (u, v) in self.joined:
                continue
            seams.append(Seam([self.corner_id[t, ku], self.corner_id[t, kv]],
                              [self.corner_id[s, ru], self.corner_id[s, rv]],
                              f"cut {u}-{v}"))
        pattern = Pattern.from_arrays(rest, tri_net, source=f"{self.source} (net)")
        if not np.array_equal(pattern.triangles, tri_net):
            raise PatternError(f"{self.source}: internal error: the net's winding flipped")
        flat = np.sort(np.array(flat, np.int64).reshape(-1, 2), axis=1)
        # a polygon's diagonals are held flat: creases at 0 degrees.  The bend links
        # alone let the cube's squares fold along them (157 degrees) while the tree
        # creases folded, and the seams then could not close
        nf, nc = len(flat), len(creases)
        creases = Creases(np.concatenate([creases.edges, flat]),
                          np.concatenate([creases.assignment, np.full(nf, "V")]),
                          np.concatenate([creases.angle, np.zeros(nf)]),
                          np.concatenate([creases.line, nc + np.arange(nf)]),
                          (*creases.line_names, *(f"polygon diagonal {i}" for i in range(nf))))
        pattern = replace(pattern, creases=creases, seams=tuple(seams))
        return Net(pattern, model_vertex, np.asarray(tri_face, np.int64), piece,
                   self.unit.copy(), flat, self.points, self.tri.copy())


def _pack_pieces(rest, tri, piece, gap):
    """Move each piece (a translation) into rows of a shelf packing, ``gap`` apart."""
    rest = rest.copy()
    n_pieces = int(piece.max()) + 1
    verts = [np.unique(tri[piece == p]) for p in range(n_pieces)]
    lo = np.array([rest[v].min(0) for v in verts])
    hi = np.array([rest[v].max(0) for v in verts])
    size = hi - lo
    width_limit = max(float(size[:, 0].max()), float(np.sqrt((size + gap).prod(1).sum()) * 1.5))
    order = np.argsort(-size[:, 1], kind="stable")
    x = y = row_h = 0.0
    for p in order:
        if x > 0 and x + size[p, 0] > width_limit:
            x, y = 0.0, y + row_h + gap
            row_h = 0.0
        rest[verts[p]] += np.array([x, y]) - lo[p]
        x += size[p, 0] + gap
        row_h = max(row_h, size[p, 1])
    return rest


def assemble_scene(net: Net, pattern_ref: str, fold_frames: int = 60,
                   glue_frames: int = 40) -> dict:
    """The scene that assembles ``net``: hold the first face, fold every crease to its
    target, zip every seam, solve.  ``pattern_ref`` is the net's path as the scene
    names it (relative to the scene file)."""
    held = np.unique(net.pattern.triangles[net.triangle_face == net.triangle_face[0]])
    return {
        "description": (f"Assemble {net.pattern.source.removesuffix(' (net)')}: "
                        f"{net.n_pieces} piece(s), {len(net.pattern.creases)} creases, "
                        f"{len(net.pattern.seams)} seams (made by paperpbd unfold)"),
        "pattern": pattern_ref,
        "steps": [{"grab": [int(v) for v in held]},
                  {"fold": {"creases": "all", "fraction": 1.0, "frames": fold_frames}},
                  {"glue": {"seams": "all", "frames": glue_frames}},
                  {"solve": {"tolerance": 1e-6, "max_iterations": 2000}}],
    }


def write_net(net: Net, path: str | Path, scene_path: str | Path | None = None) -> list[Path]:
    """Write the net as a flat mesh (OBJ or any format write_mesh knows), its creases and
    seams beside it (``NET.marks.json``, pattern/marksfile.py, with ``model_vertex``),
    and optionally the assembly scene.  Returns the paths written."""
    import json
    import os

    from paperpbd.pattern.io import atomic_write, write_mesh
    from paperpbd.pattern.marksfile import write_marks

    path = Path(path)
    flat = np.column_stack([net.pattern.rest, np.zeros(net.pattern.n_vertices)])
    written = [write_mesh(path, net.pattern, flat)]
    written.append(write_marks(path, net.pattern,
                               {"model_vertex": net.model_vertex.tolist(),
                                "flat_edges": net.flat_edges.tolist()}))
    if scene_path is not None:
        scene_path = Path(scene_path)
        ref = os.path.relpath(path.resolve(), scene_path.resolve().parent)
        scene = assemble_scene(net, Path(ref).as_posix())
        steps = ",\n  ".join(json.dumps(st) for st in scene.pop("steps"))
        head = json.dumps(scene)[:-1]
        text = f'{head},\n "steps": [\n  {steps}]}}'
        written.append(atomic_write(scene_path, lambda tmp: tmp.write_text(text + "\n")))
    return written

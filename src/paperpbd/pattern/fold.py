"""FOLD files (edemaine/fold, ``doc/spec.md``): crease patterns in, patterns (and folded
states) out.

Reading: ``vertices_coords`` (2D, or 3D on a plane z = const) are the drawing coordinates,
kept as they are in the file's ``frame_unit``; a folded form (``frame_classes`` has
"foldedForm") is read from its ``vertices_flatUnfoldCoords`` when it has them, and a
non-flat one is an error.  ``faces_vertices`` are ear-clipped into triangles (so every
face edge, crease or not, is a mesh edge); with ``spacing`` (or a file without faces and
``faces_from_edges``) the edges are re-meshed by the quality triangulation instead.

``edges_assignment``: B boundary; M, V, U creases with ``edges_foldAngle`` (degrees,
valley positive; +-180 when absent); F (flat) an ordinary mesh edge, no crease; C a cut
(the two sides are separated); J (join) an ordinary mesh edge.  A missing assignment
list makes every edge U (the spec's default), boundary edges excepted.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from paperpbd.errors import PatternError
from paperpbd.pattern.marks import Creases
from paperpbd.pattern.pattern import LENGTH_UNITS, Pattern
from paperpbd.pattern.triangulate import Layout, Line, _split_fans, mesh_lines

ASSIGNMENTS = ("B", "M", "V", "F", "U", "C", "J")
#: FOLD frame_unit values that mean "no particular unit"
UNITLESS = ("unit", "")


def read_fold(path: str | Path) -> dict:
    """The FOLD file's JSON object, checked to be one."""
    path = Path(path)
    if not path.exists():
        raise PatternError(f"{path}: no such file")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PatternError(f"{path}: unreadable FOLD file ({exc})") from None
    if not isinstance(data, dict):
        raise PatternError(f"{path}: a FOLD file is a JSON object, got {type(data).__name__}")
    return data


def _coords(path: Path, data: dict) -> np.ndarray:
    classes = data.get("frame_classes") or []
    key = "vertices_coords"
    if "foldedForm" in classes and "vertices_flatUnfoldCoords" in data:
        key = "vertices_flatUnfoldCoords"  # the crease pattern of a flat-folded form
    raw = data.get(key)
    if not isinstance(raw, list) or not raw:
        raise PatternError(f"{path}: FOLD file has no {key}")
    try:
        width = {len(v) for v in raw}
        if len(width) != 1 or width.pop() not in (2, 3):
            raise ValueError("every vertex needs 2 or 3 coordinates")
        for i, v in enumerate(raw):  # numbers, not strings numpy would read
            if not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in v):
                raise ValueError(f"vertex {i} has a coordinate that is not a number: {v!r}")
        xyz = np.array(raw, np.float64)
    except (TypeError, ValueError) as exc:
        raise PatternError(f"{path}: bad {key} ({exc})") from None
    if not np.isfinite(xyz).all():
        i = int(np.flatnonzero(~np.isfinite(xyz).all(1))[0])
        raise PatternError(f"{path}: FOLD vertex {i} has a non-finite coordinate")
    if xyz.shape[1] == 3:
        z = xyz[:, 2]
        size = float(np.linalg.norm(xyz.max(0) - xyz.min(0))) or 1.0
        if np.ptp(z) > 1e-9 * size:
            i = int(np.argmax(np.abs(z - z[0])))
            what = " (a 3D folded form; paperpbd reads crease patterns)" \
                if "foldedForm" in classes else ""
            raise PatternError(f"{path}: the FOLD faces are not planar in 2D: vertex {i} has "
                               f"z = {z[i]:.6g}, vertex 0 z = {z[0]:.6g}{what}")
        xyz = xyz[:, :2]
    return xyz


def _assignments(path: Path, data: dict, ne: int) -> list[str]:
    asg = data.get("edges_assignment")
    if asg is None:
        return ["U"] * ne
    if not isinstance(asg, list) or len(asg) != ne:
        raise PatternError(f"{path}: edges_assignment must list one letter per edge ({ne})")
    out = []
    for i, a in enumerate(asg):
        a = str(a).upper()
        if a not in ASSIGNMENTS:
            raise PatternError(f"{path}: FOLD edge {i} has unknown assignment {asg[i]!r} "
                               f"(valid: {', '.join(ASSIGNMENTS)})")
        out.append(a)
    return out


def _edges(path: Path, data: dict, n: int) -> np.ndarray:
    ev = data.get("edges_vertices", [])
    try:
        e = np.array(ev, np.int64).reshape(-1, 2)
    except (TypeError, ValueError):
        raise PatternError(f"{path}: edges_vertices must be pairs of vertex indices") from None
    bad = np.flatnonzero(((e < 0) | (e >= n)).any(1))
    if bad.size:
        raise PatternError(f"{path}: FOLD edge {bad[0]} refers to a vertex outside 0..{n - 1}")
    return e


def _angles(path: Path, data: dict, asg: list[str]) -> np.ndarray:
    fa = data.get("edges_foldAngle")
    default = np.array([{"M": -180.0, "V": 180.0, "U": 180.0}.get(a, 0.0) for a in asg])
    if fa is None:
        return default
    if not isinstance(fa, list) or len(fa) != len(asg):
        raise PatternError(f"{path}: edges_foldAngle must list one angle per edge")
    out = default.copy()
    for i, a in enumerate(fa):
        if a is None:
            continue
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not -180 <= a <= 180:
            raise PatternError(f"{path}: FOLD edge {i} has foldAngle {a!r}; expected a number "
                               "of degrees in -180..180")
        out[i] = float(a)
    # an M or V whose angle is missing or 0 (editors write 0 for "not set") folds flat
    for i, a in enumerate(asg):
        if a in ("M", "V", "U") and out[i] == 0:
            out[i] = default[i]
    return out


def _ear_clip(poly: np.ndarray, idx: list[int], path: Path, face: int) -> list[list[int]]:
    """Triangles of a simple polygon (corners (K, 2), vertex ids ``idx``), same winding."""
    k = len(idx)
    if k < 3:
        raise PatternError(f"{path}: FOLD face {face} has {k} vertices (needs 3 or more)")
    if k == 3:
        return [list(idx)]
    area = 0.5 * float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1)
                              - np.roll(poly[:, 0], -1) * poly[:, 1]))
    sign = 1.0 if area >= 0 else -1.0
    rem = list(range(k))
    tris = []
    guard = 0
    while len(rem) > 3 and guard < 10 * k * k:
        guard += 1
        m = len(rem)
        for j in range(m):
            a, b, c = rem[j - 1], rem[j], rem[(j + 1) % m]
            pa, pb, pc = poly[a], poly[b], poly[c]
            cr = sign * ((pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]))
            if cr <= 0:
                continue
            inside = False
            for r in rem:
                if r in (a, b, c):
                    continue
                if _in_triangle(poly[r], pa, pb, pc, sign):
                    inside = True
                    break
            if inside:
                continue
            tris.append([idx[a], idx[b], idx[c]])
            del rem[j]
            break
        else:
            raise PatternError(f"{path}: FOLD face {face} is not a simple polygon in 2D "
                               "(cannot triangulate it)")
    tris.append([idx[r] for r in rem])
    return tris


def _in_triangle(p, a, b, c, sign) -> bool:
    def cr(u, v, w):
        return sign * ((v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0]))

    return cr(a, b, p) >= 0 and cr(b, c, p) >= 0 and cr(c, a, p) >= 0


def load_fold(path: str | Path, spacing: float | None = None, faces_from_edges: bool = False,
              min_angle: float = 20.0, flat_faces: bool = False) -> Pattern:
    """A FOLD crease pattern as a Pattern (see the module docstring)."""
    import dataclasses

    pattern, summary = layout_fold(path, spacing, faces_from_edges, min_angle,
                                   flat_faces=flat_faces)
    return dataclasses.replace(pattern, notes=tuple(summary["problems"]))


def layout_fold(path: str | Path, spacing: float | None = None, faces_from_edges: bool = False,
                min_angle: float = 20.0, strict: bool = True,
                flat_faces: bool = False) -> tuple[Pattern, dict]:
    """Read a FOLD file; returns the Pattern and a summary (counts by assignment, pieces,
    problems) for ``info``.  ``flat_faces`` holds the faces flat, as card: every interior
    mesh edge that is no M, V or U edge (a face's triangulation, its flat 'F' edges)
    becomes a crease held at 0 degrees (a hard row), as for SVGs."""
    path = Path(path)
    data = read_fold(path)
    xy = _coords(path, data)
    n = len(xy)
    edges = _edges(path, data, n)
    asg = _assignments(path, data, len(edges))
    angle = _angles(path, data, asg)
    unit = data.get("frame_unit", "") or ""
    if unit not in UNITLESS and unit not in LENGTH_UNITS:
        raise PatternError(f"{path}: frame_unit {unit!r} is not a FOLD unit (known: "
                           f"{', '.join((*UNITLESS[:1], *LENGTH_UNITS))})")
    units = "" if unit in UNITLESS else unit
    free = set(data.get("paperpbd:edges_free", []) or [])
    faces = data.get("faces_vertices")
    summary = {"assignments": {a: asg.count(a) for a in ASSIGNMENTS}, "problems": []}
    if spacing is not None or (not faces and faces_from_edges):
        if not len(edges):
            raise PatternError(f"{path}: FOLD file has no edges_vertices to mesh")
        kinds = {"B": "outline", "M": "M", "V": "V", "U": "U", "F": "facet", "C": "cut",
                 "J": "facet"}
        lines = [Line(xy[e], "F" if i in free else kinds[a], False,
                      float("nan") if a not in "MVU" or i in free else angle[i],
                      f"FOLD edge {i}") for i, (e, a) in enumerate(zip(edges, asg, strict=True))]
        layout: Layout = mesh_lines(lines, spacing, min_angle, None, str(path), units,
                                    strict=strict, flat_faces=bool(flat_faces))
        summary["problems"] = layout.problems
        summary["pieces"] = layout.pieces
        summary["holes"] = layout.holes
        return layout.pattern, summary
    if not faces:
        raise PatternError(f"{path}: the FOLD file has no faces_vertices (pass "
                           "faces_from_edges, or a spacing, to mesh it from its edges)")
    tris = []
    for f, face in enumerate(faces):
        if not isinstance(face, list) or not all(
                isinstance(v, int) and not isinstance(v, bool) for v in face):
            raise PatternError(f"{path}: FOLD face {f} is not a list of vertex indices "
                               f"(got {face!r})")
        idx = list(face)
        if any(v < 0 or v >= n for v in idx):
            raise PatternError(f"{path}: FOLD face {f} refers to a vertex outside 0..{n - 1}")
        tris += _ear_clip(xy[idx], idx, path, f)
    tri = np.array(tris, np.int64)
    pattern = Pattern.from_arrays(xy, tri, source=str(path))
    tri = pattern.triangles
    # which mesh edges are FOLD edges
    key_of = {(min(u, v), max(u, v)): i for i, (u, v) in enumerate(edges.tolist())}
    mesh_edges = {tuple(sorted(p)) for t in tri.tolist()
                  for p in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    for (u, v), i in key_of.items():
        if (u, v) not in mesh_edges:
            raise PatternError(f"{path}: FOLD edge {i} ({u}, {v}) is not an edge of any face")
    cut_keys = {k for k, i in key_of.items() if asg[i] == "C"}
    if cut_keys:
        a3, b3 = tri[:, [1, 2, 0]], tri[:, [2, 0, 1]]
        cut = np.array([[(min(a, b), max(a, b)) in cut_keys for a, b in zip(ra, rb, strict=True)]
                        for ra, rb in zip(a3.tolist(), b3.tolist(), strict=True)])
        tri_new, origin = _split_fans(tri, cut)
        pattern = Pattern.from_arrays(xy[origin], tri_new, source=str(path))
    else:
        origin = np.arange(n)
        tri_new = tri
    # crease rows: one per M/V/U FOLD edge, with its vertices after the cut split
    new_edge = {}
    for t_old, t_new in zip(tri.tolist(), tri_new.tolist(), strict=True):
        for k in range(3):
            a, b = t_old[k], t_old[(k + 1) % 3]
            new_edge.setdefault((min(a, b), max(a, b)), (t_new[k], t_new[(k + 1) % 3]))
    rows = [i for i, a in enumerate(asg) if a in ("M", "V", "U")]
    ce = [new_edge[(min(u, v), max(u, v))] for u, v in edges[rows].tolist()]
    creases = Creases(
        edges=np.array(ce, np.int64).reshape(-1, 2),
        assignment=np.array(["F" if i in free else asg[i] for i in rows], "<U1"),
        angle=np.array([math.nan if i in free else angle[i] for i in rows], np.float64),
        line=np.arange(len(rows), dtype=np.int64),
        line_names=tuple(f"FOLD edge {i}" for i in rows))
    if flat_faces:
        creases = _hold_faces_flat(pattern.triangles, creases)
    pattern = dataclasses.replace(pattern, creases=creases, units=units)
    from scipy.sparse.csgraph import connected_components

    from paperpbd.pattern.triangulate import _adjacent_triangles
    adj = _adjacent_triangles(pattern.triangles)
    from scipy.sparse import coo_matrix

    g = coo_matrix((np.ones(len(adj)), (adj[:, 0], adj[:, 1])),
                   shape=(pattern.n_triangles,) * 2)
    summary["pieces"] = int(connected_components(g, directed=False)[0])
    summary["holes"] = None
    return pattern, summary


def _hold_faces_flat(tri: np.ndarray, creases: Creases) -> Creases:
    """``creases`` plus a 0-degree crease on every interior edge of the triangles that is
    no crease (named "flat face edge k", as the SVG reader names them)."""
    sides = np.sort(np.stack([tri.ravel(), tri[:, [1, 2, 0]].ravel()], 1), axis=1)
    inner, count = np.unique(sides, axis=0, return_counts=True)
    have = {tuple(e) for e in creases.edges.tolist()}
    return creases.with_held_flat(
        [x for x in inner[count == 2].tolist() if tuple(x) not in have])


def write_fold(path: str | Path, pattern: Pattern, positions: np.ndarray | None = None) -> Path:
    """Write a pattern as a FOLD crease pattern (and, with positions (N, 3), its folded state
    as a second frame of class "foldedForm"), atomically.

    Edges: B on the boundary, M/V/U from the creases (with edges_foldAngle), F for the
    other mesh edges; free creases (assignment F in paperpbd) are written as U and listed
    in "paperpbd:edges_free".
    """
    from paperpbd.core.files import atomic_write

    path = Path(path)
    tri = pattern.triangles
    a = np.concatenate([tri[:, 0], tri[:, 1], tri[:, 2]])
    b = np.concatenate([tri[:, 1], tri[:, 2], tri[:, 0]])
    und = np.sort(np.stack([a, b], 1), axis=1)
    uniq, counts = np.unique(und, axis=0, return_counts=True)
    asg = np.where(counts == 1, "B", "F").astype("<U1")
    ang = np.zeros(len(uniq))
    free = []
    cr = pattern.creases
    if len(cr):
        key = uniq[:, 0] * pattern.n_vertices + uniq[:, 1]
        ck = cr.edges[:, 0] * pattern.n_vertices + cr.edges[:, 1]
        pos = np.searchsorted(key, ck)
        for r, p in enumerate(pos.tolist()):
            if cr.assignment[r] == "F":
                asg[p], ang[p] = "U", 0.0
                free.append(p)
            else:
                asg[p], ang[p] = cr.assignment[r], float(cr.angle[r])
    data = {
        "file_spec": 1.1,
        "file_creator": "paperpbd",
        "file_classes": ["singleModel"],
        "frame_classes": ["creasePattern"],
        "frame_unit": pattern.units or "unit",
        "vertices_coords": pattern.rest.tolist(),
        "faces_vertices": tri.tolist(),
        "edges_vertices": uniq.tolist(),
        "edges_assignment": asg.tolist(),
        "edges_foldAngle": ang.tolist(),
    }
    if free:
        data["paperpbd:edges_free"] = free
    if positions is not None:
        x = np.asarray(positions, np.float64)
        if x.shape != (pattern.n_vertices, 3):
            raise PatternError(f"{path}: positions must be {pattern.n_vertices} x 3, got "
                               f"{x.shape}")
        data["file_frames"] = [{"frame_classes": ["foldedForm"], "frame_parent": 0,
                                "frame_inherit": True, "frame_attributes": ["3D"],
                                "vertices_coords": x.tolist()}]
    text = json.dumps(data, indent=1)
    return atomic_write(path, lambda tmp: tmp.write_text(text))

"""Creases and seams beside a mesh file: the sidecar ``NET.marks.json``.

Mesh formats hold no crease or seam, so ``write_marks`` stores them next to the mesh
(``net.obj`` -> ``net.marks.json``) and ``load_pattern`` reads them back.  Format
(vertex ids are the mesh's, 0-based, in file order)::

    {"paperpbd_marks": 1,
     "vertices": 14,
     "creases": [{"edge": [i, j], "assignment": "M", "angle": -90.0, "name": "..."}],
     "seams": [{"a": [p, q], "b": [r, s], "label": "cut 0-1"}],
     "model_vertex": [...]}            # optional: net vertex -> model vertex (unfold)

``assignment`` is M, V, U or F; ``angle`` in degrees with FOLD's signs (null for F);
each crease entry is one drawn line (its ``name`` appears in messages).  A seam's
``a``/``b`` are boundary-path waypoints (constraints/glue.py), ``a[0]`` meets ``b[0]``.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from paperpbd.errors import PatternError
from paperpbd.pattern.marks import Creases, Seam

MARKS_SUFFIX = ".marks.json"


def marks_path(mesh_path: str | Path) -> Path:
    """The sidecar of a mesh file: ``net.obj`` -> ``net.marks.json``."""
    p = Path(mesh_path)
    return p.with_name(p.stem + MARKS_SUFFIX)


def marks_to_json(pattern, extra: dict | None = None) -> dict:
    c = pattern.creases
    names = c.line_names
    creases = [{"edge": [int(e[0]), int(e[1])], "assignment": str(a),
                "angle": None if not np.isfinite(ang) else float(ang),
                "name": names[ln] if ln < len(names) else f"line {ln}"}
               for e, a, ang, ln in zip(c.edges, c.assignment, c.angle, c.line, strict=True)]
    seams = [{"a": s.a.tolist(), "b": s.b.tolist(), "label": s.label} for s in pattern.seams]
    out = {"paperpbd_marks": 1, "vertices": int(pattern.n_vertices), "creases": creases,
           "seams": seams}
    out.update(extra or {})
    return out


def write_marks(mesh_path: str | Path, pattern, extra: dict | None = None) -> Path:
    """Write the pattern's creases and seams beside ``mesh_path``; returns the sidecar path."""
    from paperpbd.core.files import atomic_write

    path = marks_path(mesh_path)
    data = marks_to_json(pattern, extra)
    # one line per crease and seam: small, and a diff shows what changed
    parts = []
    for key, value in data.items():
        if isinstance(value, list) and value and isinstance(value[0], dict):
            rows = ",\n  ".join(json.dumps(v) for v in value)
            parts.append(f'"{key}": [\n  {rows}]')
        else:
            parts.append(f'"{key}": {json.dumps(value)}')
    text = "{" + ",\n ".join(parts) + "}"

    return atomic_write(path, lambda tmp: tmp.write_text(text + "\n"))


def read_marks(path: str | Path, n_vertices: int) -> tuple[Creases, tuple[Seam, ...]]:
    """Creases and seams of a sidecar file, checked against a mesh of ``n_vertices``."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise PatternError(f"{path}: cannot read marks file ({exc})") from None
    if not isinstance(data, dict) or data.get("paperpbd_marks") != 1:
        raise PatternError(f"{path}: not a paperpbd marks file (no \"paperpbd_marks\": 1)")
    if data.get("vertices", n_vertices) != n_vertices:
        raise PatternError(f"{path}: written for a mesh of {data['vertices']} vertices, but "
                           f"the mesh has {n_vertices}")

    def vid(v, where):
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < n_vertices:
            raise PatternError(f"{path}: {where}: vertex {v!r} is not in 0..{n_vertices - 1}")
        return v

    for key in ("creases", "seams"):
        if not isinstance(data.get(key, []), list):
            raise PatternError(f"{path}: {key} must be a list, got "
                               f"{type(data[key]).__name__}")
    edges, assign, angle, names = [], [], [], []
    for q, c in enumerate(data.get("creases", [])):
        where = f"creases[{q}]"
        try:
            e = [vid(v, where) for v in c["edge"]]
            a = c["assignment"]
            ang = c.get("angle")
        except (KeyError, TypeError):
            raise PatternError(f"{path}: {where}: expected {{\"edge\": [i, j], "
                               "\"assignment\": ..., \"angle\": ...}") from None
        if len(e) != 2 or a not in ("M", "V", "U", "F"):
            raise PatternError(f"{path}: {where}: needs an edge of 2 vertices and an "
                               "assignment M, V, U or F")
        if a != "F" and (isinstance(ang, bool) or not isinstance(ang, (int, float))):
            raise PatternError(f"{path}: {where}: angle must be a number of degrees")
        edges.append(e)
        assign.append(a)
        angle.append(np.nan if a == "F" else float(ang))
        names.append(str(c.get("name", f"{path.name} crease {q}")))
    creases = Creases(np.array(edges, np.int64).reshape(-1, 2), np.array(assign, "<U1"),
                      np.array(angle, np.float64), np.arange(len(edges)), tuple(names))
    seams = []
    for q, s in enumerate(data.get("seams", [])):
        where = f"seams[{q}]"
        try:
            a = [vid(v, where) for v in s["a"]]
            b = [vid(v, where) for v in s["b"]]
        except (KeyError, TypeError):
            raise PatternError(f"{path}: {where}: expected {{\"a\": [P, Q], "
                               "\"b\": [R, S]}") from None
        seams.append(Seam(a, b, str(s.get("label", f"{q}"))))
    return creases, tuple(seams)


def attach_marks(pattern, mesh_path: str | Path):
    """The pattern with the creases and seams of its sidecar, if ``mesh_path`` has one."""
    side = marks_path(mesh_path)
    if not side.exists():
        return pattern
    creases, seams = read_marks(side, pattern.n_vertices)
    return replace(pattern, creases=creases, seams=seams)

"""Reading patterns from files and writing result meshes (atomically)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from paperpbd.core.files import atomic_write  # noqa: F401 - re-exported: pattern.io.atomic_write
from paperpbd.errors import PatternError
from paperpbd.pattern.pattern import Pattern

#: extensions meshio reads that we accept for patterns (OBJ is read by our own parser)
PATTERN_EXTENSIONS = (".obj", ".ply", ".vtk", ".vtu", ".stl", ".off", ".msh", ".xdmf", ".mesh")
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
#: drawn patterns, meshed on reading, and the options each reader takes
DRAWING_OPTIONS = {
    ".svg": ("spacing", "convention", "colours", "mountain", "valley", "tolerance",
             "min_angle", "snap", "tabs", "fold_angle", "flat_faces"),
    ".fold": ("spacing", "faces_from_edges", "min_angle", "flat_faces"),
}


def load_pattern(path: str | Path, texture: str | Path | None = None, **options) -> Pattern:
    """Load a pattern file as a Pattern.

    Triangle meshes (OBJ, PLY, VTK, ...): z = 0 or constant-z input is taken as 2D;
    tilted planar input is rotated flat; non-planar input is an error, except a paperpbd
    result mesh, whose point data ``rest`` holds the flat pattern.  Drawings (.svg, .fold)
    are meshed on reading with ``options`` (DRAWING_OPTIONS; see pattern/svg.py and
    pattern/fold.py), keeping their units and coordinates.
    """
    path = Path(path)
    if not path.exists():
        raise PatternError(f"{path}: no such file")
    if path.is_dir():
        raise PatternError(f"{path}: is a directory, not a mesh file")
    ext = path.suffix.lower()
    if ext in DRAWING_OPTIONS:
        return _load_drawing(path, ext, texture, options)
    if options:
        raise PatternError(f"{path}: options {', '.join(sorted(options))} apply to drawn "
                           f"patterns ({', '.join(DRAWING_OPTIONS)}) only")
    if ext not in PATTERN_EXTENSIONS:
        raise PatternError(f"{path}: cannot read pattern format '{ext or '(none)'}'; "
                           f"valid extensions: "
                           f"{', '.join(PATTERN_EXTENSIONS + tuple(DRAWING_OPTIONS))}")
    units = ""
    if ext == ".obj":
        points, tri, uv, tex = _read_obj(path)
        units = _obj_units(path)
    else:
        points, tri, uv, tex, rest = _read_meshio(path)
        if rest is not None:
            points = rest
    if texture is not None:
        tex = Path(texture)
    if tex is not None:
        check_texture(tex, f"{path}")
    rest2d = _flatten(points, path)
    pattern = Pattern.from_arrays(rest2d, tri, uv, texture=tex, source=str(path))
    if units:
        import dataclasses

        pattern = dataclasses.replace(pattern, units=units)
    from paperpbd.pattern.marksfile import attach_marks  # creases/seams in NET.marks.json

    return attach_marks(pattern, path)


def _obj_units(path: Path) -> str:
    """The unit a paperpbd OBJ names in its header comment ("# paperpbd units: mm")."""
    with open(path, errors="replace") as f:
        for _, line in zip(range(5), f, strict=False):
            if line.startswith("# paperpbd units:"):
                return line.split(":", 1)[1].strip()
    return ""


def _load_drawing(path: Path, ext: str, texture, options: dict) -> Pattern:
    import dataclasses

    unknown = sorted(set(options) - set(DRAWING_OPTIONS[ext]))
    if unknown:
        raise PatternError(f"{path}: unknown option(s) {', '.join(unknown)} for {ext} files "
                           f"(valid: {', '.join(DRAWING_OPTIONS[ext])})")
    if ext == ".svg":
        from paperpbd.pattern.svg import load_svg

        pattern = load_svg(path, **options)
    else:
        from paperpbd.pattern.fold import load_fold

        pattern = load_fold(path, **options)
    if texture is not None:
        check_texture(Path(texture), f"{path}")
        pattern = dataclasses.replace(pattern, texture=Path(texture))
    return pattern


def check_texture(tex: Path, where: str) -> None:
    if not tex.exists():
        raise PatternError(f"{where}: texture image {tex} not found")
    if tex.suffix.lower() not in IMAGE_EXTENSIONS:
        raise PatternError(f"{where}: texture {tex} is not an image "
                           f"(expected one of {', '.join(IMAGE_EXTENSIONS)})")
    try:
        from PIL import Image

        with Image.open(tex) as im:
            im.verify()
    except Exception as exc:  # noqa: BLE001 - any decoder failure means "not an image"
        raise PatternError(f"{where}: texture {tex} is not a readable image ({exc})") from None


def read_meshio(path: Path):
    """``meshio.read(path)``, or a PatternError of one line saying why it cannot."""
    import contextlib
    import io as _io

    import meshio

    chatter = _io.StringIO()
    try:
        # meshio prints and calls sys.exit on some unreadable files
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            return meshio.read(path)
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - all of them mean unreadable
        detail = str(exc) if not isinstance(exc, SystemExit) else chatter.getvalue()
        # numpy's loadtxt errors span lines (a truncated PLY: "Some errors were
        # detected !\n    Line #2 (got 2 columns instead of 3)")
        detail = " ".join(detail.split()) or "unknown format error"
        raise PatternError(f"{path}: cannot read mesh ({detail})") from None


def _read_meshio(path: Path):
    mesh = read_meshio(path)
    tris = [c.data for c in mesh.cells if c.type == "triangle"]
    others = sorted({c.type for c in mesh.cells} - {"triangle", "line", "vertex"})
    if not tris:
        what = f" (it has {', '.join(others)} cells)" if others else ""
        raise PatternError(f"{path}: the mesh has no triangles{what}")
    if others:
        raise PatternError(f"{path}: patterns must be triangle meshes; found {', '.join(others)} "
                           "cells (triangulate them first)")
    tri = np.concatenate(tris)
    pd = mesh.point_data
    uv = pd.get("uv", pd.get("obj:vt"))
    rest = pd.get("rest")
    if rest is not None:
        rest = np.asarray(rest, dtype=np.float64)
        if rest.ndim != 2 or rest.shape[1] < 2 or rest.shape[0] != len(mesh.points):
            raise PatternError(f"{path}: point data 'rest' must be N x 2, got {rest.shape}")
        rest = rest[:, :2]
    return mesh.points, tri, uv, None, rest


def _read_obj(path: Path):
    """OBJ reader that honours separate v/vt indices (unfolding tools write them)."""
    verts, uvs, faces, tex = [], [], [], None
    try:
        lines = path.read_text(errors="strict").splitlines()
    except (UnicodeDecodeError, OSError) as exc:
        raise PatternError(f"{path}: cannot read OBJ file ({exc})") from None
    for lineno, line in enumerate(lines, 1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        try:
            if parts[0] == "v":
                verts.append([float(p) for p in parts[1:4]])
            elif parts[0] == "vt":
                uvs.append([float(p) for p in parts[1:3]])
            elif parts[0] == "f":
                corners = []
                for p in parts[1:]:
                    f = p.split("/")
                    vi = int(f[0])
                    ti = int(f[1]) if len(f) > 1 and f[1] else None
                    corners.append((vi, ti))
                if len(corners) < 3:
                    raise ValueError("a face needs 3 corners")
                # fan-triangulate polygons
                for k in range(1, len(corners) - 1):
                    faces.append((corners[0], corners[k], corners[k + 1], lineno))
            elif parts[0] == "mtllib" and len(parts) > 1:
                mtl = path.parent / " ".join(parts[1:])
                if not mtl.is_file():
                    # as a missing texture image is (check_texture): the pattern would
                    # load without the design the user printed
                    raise PatternError(f"{path}:{lineno}: material library {mtl} not found "
                                       "(remove the mtllib line to load the mesh without "
                                       "its texture)")
                tex = _texture_from_mtl(mtl) or tex
        except ValueError as exc:
            raise PatternError(f"{path}:{lineno}: malformed OBJ line {line.strip()!r} ({exc})")\
                from None
    if not faces:
        raise PatternError(f"{path}: the mesh has no triangles")
    nv, nt = len(verts), len(uvs)

    def resolve(i, n, what, lineno):
        j = i - 1 if i > 0 else n + i
        if not 0 <= j < n:
            raise PatternError(f"{path}:{lineno}: face refers to {what} {i}, but the file has {n}")
        return j

    # vertices keep their file order; a vertex with several UVs (a seam) gets one extra
    # vertex per additional UV, appended at the end
    implicit_uv = nt == nv  # meshio and others write "f 1 2 3" with one vt per v
    points = [list(v) for v in verts]
    uv_out: list = [uvs[i] if implicit_uv else None for i in range(nv)]
    first_uv: dict[int, int | None] = {}
    extra: dict[tuple[int, int], int] = {}
    tri = []
    for face in faces:
        lineno = face[3]
        t = []
        for vi, ti in face[:3]:
            v = resolve(vi, nv, "vertex", lineno)
            u = resolve(ti, nt, "texture vertex", lineno) if ti is not None else None
            if u is None or first_uv.setdefault(v, u) == u:
                if u is not None:
                    uv_out[v] = uvs[u]
                t.append(v)
                continue
            if (v, u) not in extra:
                extra[(v, u)] = len(points)
                points.append(list(verts[v]))
                uv_out.append(uvs[u])
            t.append(extra[(v, u)])
        tri.append(t)
    if any(len(p) < 2 for p in points):
        raise PatternError(f"{path}: a vertex line has fewer than 2 coordinates")
    points = np.array([p + [0.0] * (3 - len(p)) for p in points], dtype=np.float64)
    have_uv = [u is not None for u in uv_out]
    uv = np.array(uv_out, dtype=np.float64) if all(have_uv) else None
    return points, np.array(tri, dtype=np.int64), uv, tex


def _texture_from_mtl(mtl: Path) -> Path | None:
    for line in mtl.read_text(errors="replace").splitlines():
        parts = line.split()
        if parts and parts[0] == "map_Kd" and len(parts) > 1:
            return mtl.parent / parts[-1]
    return None


def _flatten(points: np.ndarray, path: Path) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] < 2:
        raise PatternError(f"{path}: points must be N x 2 or N x 3, got shape {points.shape}")
    bad = np.flatnonzero(~np.isfinite(points).all(axis=1))
    if bad.size:
        raise PatternError(f"{path}: vertex {bad[0]} has a non-finite coordinate "
                           f"{points[bad[0]].tolist()}")
    from paperpbd.pattern.validate import MAX_COORDINATE

    huge = np.flatnonzero((np.abs(points) > MAX_COORDINATE).any(axis=1))
    if huge.size:
        raise PatternError(f"{path}: vertex {huge[0]} has a coordinate beyond "
                           f"{MAX_COORDINATE:g} {points[huge[0]].tolist()}; scale it down")
    if points.shape[1] == 2:
        return points
    size = float(np.linalg.norm(points.max(0) - points.min(0))) or 1.0
    z = points[:, 2]
    if np.ptp(z) <= 1e-9 * size:
        return points[:, :2].copy()
    centre = points.mean(axis=0)
    _, s, vt = np.linalg.svd(points - centre, full_matrices=False)
    normal = vt[2]
    off = (points - centre) @ normal
    worst = int(np.argmax(np.abs(off)))
    if abs(off[worst]) > 1e-6 * size:
        raise PatternError(f"{path}: the mesh is not planar (vertex {worst} lies "
                           f"{abs(off[worst]):.3g} off the best-fit plane; sheet size {size:.3g}); "
                           "a pattern must be a flat sheet")
    if normal[2] < 0:
        normal = -normal
    e1 = vt[0] - normal * (vt[0] @ normal)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    rel = points - centre
    return np.stack([rel @ e1, rel @ e2], axis=1)


MESH_OUTPUT_EXTENSIONS = (".vtu", ".vtk", ".ply", ".obj", ".stl", ".off", ".xdmf", ".msh",
                          ".fold")


def write_mesh(path: str | Path, pattern: Pattern, positions: np.ndarray,
               point_data: dict | None = None) -> Path:
    """Write a deformed sheet; point data ``rest`` (N x 2) and ``uv`` (N x 2) go along.

    Formats without point data (OBJ keeps only the UVs, as vt) drop what they cannot hold.
    """
    import meshio

    path = Path(path)
    ext = path.suffix.lower()
    if ext not in MESH_OUTPUT_EXTENSIONS:
        raise PatternError(f"{path}: cannot write mesh format '{ext or '(none)'}'; "
                           f"valid extensions: {', '.join(MESH_OUTPUT_EXTENSIONS)}")
    if ext == ".fold":  # the crease pattern and a "foldedForm" frame of the positions
        from paperpbd.pattern.fold import write_fold

        return write_fold(path, pattern, positions)
    data = {"rest": np.asarray(pattern.rest), "uv": np.asarray(pattern.uv)}
    data.update(point_data or {})
    if ext == ".obj":
        data = {"obj:vt": np.asarray(pattern.uv)}
    elif ext in (".stl", ".off"):
        data = {}
    mesh = meshio.Mesh(np.asarray(positions, dtype=np.float64),
                       [("triangle", np.asarray(pattern.triangles))], point_data=data)

    def write(tmp: Path):
        meshio.write(tmp, mesh, binary=True) if ext in (".ply", ".stl", ".vtk") else \
            meshio.write(tmp, mesh)

    return atomic_write(path, write)

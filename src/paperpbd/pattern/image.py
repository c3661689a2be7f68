"""Patterns from a texture image (paper section 2, Fig. 2).

The user gives points on the image (pixel coordinates: x to the right, y down, as
an image viewer shows them); they are Delaunay-triangulated (scipy).  The convex hull
covers concave parts and holes, so triangles outside the shape are removed: those
the user lists, and automatically those whose area lies mostly outside the shape as
the image shows it (its alpha channel, or where it differs from the background
colour).  Without points, points are placed automatically: the shape's outline
(marching squares on the mask, simplified so corners stay sharp, then resampled at
the spacing) and interior points on a triangular lattice at the same spacing.

Line art (dark ink on a plain light background, the ink covering little of what its
outlines enclose: a printed or scanned net) is recognised: the paper is the inside of
the outermost outline up to the middle of its ink, and, with automatic points, it is
meshed by the constrained quality triangulation (pattern/triangulate.py) with every
straight interior ink line that runs from outline to outline (solid, dashed or
dash-dot) as an unassigned crease, a mesh edge exactly.

Rest coordinates are the pixel coordinates scaled so that the image is ``width``
wide (in ``units``, kept in the Pattern), with y up; UVs are ``(x / W, 1 - y / H)``,
so the image maps onto the sheet as it looks on screen.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from paperpbd.core.topology import corner_fans
from paperpbd.errors import PatternError
from paperpbd.pattern.pattern import Pattern

#: a triangle is kept when at least this fraction of its sample points lies in the shape
KEEP_FRACTION = 0.5
#: corners of the outline survive simplification when they stick out more than this (pixels)
OUTLINE_TOLERANCE = 0.75
#: background colour distance (max over RGB channels, 0..255) above which a pixel is shape
DEFAULT_COLOUR_TOLERANCE = 40
ALPHA_THRESHOLD = 128
#: line art: ink darker than this (median luminance, 0..255) on paper lighter than
#: PAPER_LIGHT, covering less than LINE_ART_FILL of the area its outlines enclose
INK_DARK = 110
PAPER_LIGHT = 170
LINE_ART_FILL = 0.5


@dataclass
class ImageMesh:
    """The outcome of meshing an image.

    Attributes:
        pattern: the Pattern (rest in pattern units, uv in [0, 1], texture = the image).
        points: (K, 2) float64 pixel coordinates of all input points.
        delaunay: (T, 3) int64 the full Delaunay triangulation of ``points``
            (the indices that ``delete`` refers to).
        kept: (T,) bool which Delaunay triangles survived.
        inside: (T,) float64 fraction of each triangle's samples inside the shape.
        mask: (H, W) bool the shape as read from the image.
        scale: pattern units per pixel.
    """

    pattern: Pattern
    points: np.ndarray
    delaunay: np.ndarray
    kept: np.ndarray
    inside: np.ndarray
    mask: np.ndarray
    scale: float
    notes: list[str] = field(default_factory=list)


# ---------------------------------------------------------------------------- the image


def load_image(path: str | Path) -> np.ndarray:
    """(H, W, 4) uint8 RGBA pixels of an image file (row 0 at the top)."""
    from PIL import Image

    path = Path(path)
    if not path.exists():
        raise PatternError(f"{path}: no such image")
    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGBA")).copy()
    except (OSError, ValueError) as exc:
        raise PatternError(f"{path}: cannot read image ({exc})") from None


def shape_mask(rgba: np.ndarray, background=None,
               tolerance: float = DEFAULT_COLOUR_TOLERANCE) -> tuple[np.ndarray, str]:
    """(H, W) bool: which pixels belong to the shape, and how that was decided.

    The alpha channel decides when it is not fully opaque (alpha >= 128 is shape) and no
    background colour is given; otherwise pixels farther than ``tolerance`` (max over
    R, G, B) from the background colour are shape.  The background colour defaults to
    the median colour of the image's border pixels.
    """
    alpha = rgba[..., 3]
    if background is None and alpha.min() < 255:
        return alpha >= ALPHA_THRESHOLD, "alpha channel"
    rgb = rgba[..., :3].astype(np.int32)
    if background is None:
        border = np.concatenate([rgb[0], rgb[-1], rgb[:, 0], rgb[:, -1]])
        background = np.median(border, axis=0)
        how = f"background colour {tuple(int(c) for c in background)} (from the border)"
    else:
        how = f"background colour {tuple(int(c) for c in background)}"
    diff = np.abs(rgb - np.asarray(background, dtype=np.int32)).max(axis=2)
    return (diff > tolerance) & (alpha >= ALPHA_THRESHOLD), how


def line_art_paper(rgba: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The paper of a line-art image, or None when the image is not line art.

    Line art is dark ink on a plain light background whose ink covers little of the area
    its outlines enclose (a printed net: outline and fold lines, not a filled shape).  The
    paper is everything inside the outermost ink outlines, up to the middle of the
    outline's ink (an outline ``w`` px wide is paper from ``w / 2`` px inside its outer
    edge, ``w`` = ink area / half the ink's perimeter); interior ink lines are paper too.

    Args:
        rgba: (H, W, 4) uint8 pixels.
        mask: (H, W) bool the ink (pixels that differ from the background).

    Returns: ((H, W) bool paper, ink width in px) or None.
    """
    from scipy.ndimage import binary_fill_holes, distance_transform_edt

    if not mask.any() or mask.all():
        return None
    lum = rgba[..., :3].astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    if np.median(lum[mask]) > INK_DARK or np.median(lum[~mask]) < PAPER_LIGHT:
        return None
    filled = binary_fill_holes(mask)
    if mask.sum() >= LINE_ART_FILL * filled.sum():
        return None
    perimeter = sum(float(np.linalg.norm(np.diff(np.vstack([ln, ln[:1]]), axis=0),
                                         axis=1).sum()) for ln in outline_polylines(mask))
    width = 2.0 * float(mask.sum()) / max(perimeter, 1.0)
    # distance of each pixel centre to the nearest pixel outside the outline: the outer
    # ink edge lies half a pixel out, so the middle of the ink is at w / 2 + 1/2 from it
    dist = distance_transform_edt(np.pad(filled, 1))[1:-1, 1:-1]
    paper = dist >= 0.5 * width + 0.5
    if not paper.any():
        return None
    return paper, width


#: an interior ink stroke is a piece of a fold line when at least this many ink widths
#: long and no wider than FOLD_MAX_WIDTH ink widths (shorter blobs: text, specks)
FOLD_MIN_LENGTH = 2.5
FOLD_MAX_WIDTH = 2.5
#: strokes join one line when their directions differ by at most this (degrees; a short
#: dash's own direction is only this good) and they lie within an ink width of it
FOLD_JOIN_ANGLE = 10.0


def fold_lines(ink: np.ndarray, paper: np.ndarray, width: float) -> list[np.ndarray]:
    """Straight interior ink lines of a line drawing (candidate creases).

    The ink inside the paper, away from its outline, is split into connected strokes; a
    long thin stroke is a line piece (its principal axis, end to end).  Pieces on one
    line (the dashes of a dashed or dash-dot fold) join it, longest first, and the line
    is refitted through all of them.

    Args:
        ink: (H, W) bool the ink.  paper: (H, W) bool the paper (line_art_paper).
        width: ink width in px.

    Returns: list of (2, 2) float64 segment ends in pixel coordinates (x right, y down).
    """
    from scipy.ndimage import distance_transform_edt
    from scipy.ndimage import label as components

    inside = distance_transform_edt(paper) > 1.5 * width + 1.0
    labels, n = components(ink & inside, structure=np.ones((3, 3)))
    pieces = []
    for k in range(1, n + 1):
        yy, xx = np.nonzero(labels == k)
        if len(xx) < 3:
            continue
        p = np.stack([xx + 0.5, yy + 0.5], 1)
        c = p.mean(0)
        d = np.linalg.svd(p - c, full_matrices=False)[2][0]
        t = (p - c) @ d
        thick = float(np.ptp((p - c) @ np.array([-d[1], d[0]])))
        if np.ptp(t) >= FOLD_MIN_LENGTH * width and thick <= FOLD_MAX_WIDTH * width + 1:
            pieces.append(np.array([c + t.min() * d, c + t.max() * d]))
    pieces.sort(key=lambda q: -np.linalg.norm(q[1] - q[0]))
    cos_join = np.cos(np.radians(FOLD_JOIN_ANGLE))
    lines: list[list[np.ndarray]] = []
    for q in pieces:
        dq = (q[1] - q[0]) / np.linalg.norm(q[1] - q[0])
        for ln in lines:
            pts = np.concatenate(ln)
            c = pts.mean(0)
            d = np.linalg.svd(pts - c, full_matrices=False)[2][0]
            normal = np.array([-d[1], d[0]])
            # a short piece's own direction says little: its ends' offset decides
            short = np.linalg.norm(q[1] - q[0]) < 6 * width
            if (short or abs(dq @ d) >= cos_join) and \
                    np.abs((q - c) @ normal).max() <= width + 1.0:
                ln.append(q)
                break
        else:
            lines.append([q])
    out = []
    for ln in lines:
        pts = np.concatenate(ln)
        c = pts.mean(0)
        d = np.linalg.svd(pts - c, full_matrices=False)[2][0]
        t = (pts - c) @ d
        out.append(np.array([c + t.min() * d, c + t.max() * d]))
    return out


def _extend_to_outline(seg: np.ndarray, polys: list[np.ndarray], reach: float,
                       slack: float) -> np.ndarray | None:
    """The segment (2, 2) with each end moved along its line, outwards, onto the nearest
    outline edge within ``reach`` px (a fold's ink stops short of the outline's ink);
    ``slack`` px of tolerance where the line meets an outline corner.  None when an end
    finds no outline that near, or when the drawn part is under half the extended line
    (not a fold from edge to edge: a digit, a mark)."""
    out = seg.copy()
    d = seg[1] - seg[0]
    d = d / np.linalg.norm(d)
    for end, sign in ((0, -1.0), (1, 1.0)):
        p, r = seg[end], sign * d
        best = None
        for poly in polys:
            a, b = poly, np.roll(poly, -1, axis=0)
            e = b - a
            ln = np.maximum(np.linalg.norm(e, axis=1), 1e-12)
            den = r[0] * e[:, 1] - r[1] * e[:, 0]
            ok = np.abs(den) > 1e-9 * ln
            w = a - p
            den = np.where(ok, den, 1.0)
            t = (w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]) / den
            u = (w[:, 0] * r[1] - w[:, 1] * r[0]) / den
            pad = slack / ln
            hit = ok & (t >= -slack) & (t <= reach) & (u >= -pad) & (u <= 1 + pad)
            if hit.any():
                tt = float(t[hit].min())
                if best is None or tt < best:
                    best = tt
        if best is None:
            return None
        q = p + best * r
        # a fold that ends in an outline corner ends exactly there
        corners = np.concatenate(polys)
        k = int(np.argmin(np.linalg.norm(corners - q, axis=1)))
        out[end] = corners[k] if np.linalg.norm(corners[k] - q) <= slack else q
    drawn = np.linalg.norm(seg[1] - seg[0])
    if drawn < 0.5 * np.linalg.norm(out[1] - out[0]):
        return None
    return out


#: the most mesh points an image's spacing may ask for (about twice as many triangles:
#: the drawings' limit, triangulate.py MAX_TRIANGLES); a 64 x 64 image at 0.001 px
#: ran on for ever
MAX_IMAGE_POINTS = 2.5e6


def _check_point_count(image, area_px: float, spacing: float) -> None:
    if area_px / spacing ** 2 > MAX_IMAGE_POINTS:
        raise PatternError(f"{image}: a spacing of {spacing:g} px would place about "
                           f"{area_px / spacing ** 2:.3g} points (more than "
                           f"{MAX_IMAGE_POINTS:g}); give a larger --spacing")


def _mesh_line_art(image, rgba, ink, paper, width_px, spacing, width, units, notes):
    """A line drawing as a pattern: the paper's outlines and the interior fold lines
    (unassigned creases: a drawing does not say which way) meshed by the constrained
    quality triangulation, so every candidate crease is a mesh edge."""
    from paperpbd.pattern.triangulate import Line, mesh_lines

    h, w = rgba.shape[:2]
    scale = float(width) / w
    spacing = float(spacing or max(h, w) / 24.0)
    _check_point_count(image, float(h * w), spacing)
    polys = []
    for line in outline_polylines(paper):
        corners = simplify_closed(sharpen_corners(line), OUTLINE_TOLERANCE)
        if len(corners) >= 3 and np.linalg.norm(
                np.diff(np.vstack([corners, corners[:1]]), axis=0), axis=1).sum() >= 3 * spacing:
            polys.append(corners)
    if not polys:
        raise PatternError(f"{image}: the paper is too small for a spacing of {spacing:g} px")
    found = fold_lines(ink, paper, width_px)
    # the outline's half ink and the band left out (1.5 w + 1), more in an acute corner,
    # and a dash that fell short or a gap: a few ink widths, or 5% of the image
    reach = max(5 * width_px + 5, 0.05 * max(h, w))
    folds = [f for f in (_extend_to_outline(sg, polys, reach, width_px + 1.0) for sg in found)
             if f is not None]
    if len(folds) < len(found):
        notes.append(f"ignored {len(found) - len(folds)} interior ink line(s) that do not "
                     "reach the outline")

    def rest(p):
        return np.stack([p[:, 0] * scale, (h - p[:, 1]) * scale], 1)

    lines = [Line(rest(q), "outline", True, name=f"outline {k}") for k, q in enumerate(polys)]
    lines += [Line(rest(q), "U", False, name=f"ink line {k}") for k, q in enumerate(folds)]
    layout = mesh_lines(lines, spacing * scale, source=str(image), units=units,
                        page=(0.0, 0.0, w * scale, h * scale), strict=False)
    import dataclasses

    pattern = dataclasses.replace(layout.pattern, texture=image)
    notes.append(f"meshed inside {len(polys)} outline(s) with {len(folds)} interior ink "
                 f"line(s) as unassigned creases (constrained triangulation, spacing "
                 f"{spacing:g} px)")
    notes += [f"note: {m}" for m in layout.problems]
    pix = np.stack([pattern.rest[:, 0] / scale, h - pattern.rest[:, 1] / scale], 1)
    m = pattern.n_triangles
    return ImageMesh(pattern, pix, pattern.triangles.copy(), np.ones(m, bool), np.ones(m),
                     paper, scale, notes)


def read_points_csv(path: str | Path) -> np.ndarray:
    """(K, 2) float64 pixel coordinates from a CSV of ``x,y`` rows (a header line, blank
    lines and ``#`` comments are skipped; extra columns are an error)."""
    path = Path(path)
    if not path.exists():
        raise PatternError(f"{path}: no such points file")
    pts, line_of, skipped = [], {}, None
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        cells = [c.strip() for c in s.replace(";", ",").replace("\t", ",").split(",")]
        cells = [c for c in cells if c] if len(cells) > 2 else cells
        try:
            if len(cells) != 2:
                raise ValueError(f"expected 2 columns x,y, got {len(cells)}")
            x, y = float(cells[0]), float(cells[1])
        except ValueError as exc:
            if not pts and lineno == 1 or not pts and all(not _is_number(c) for c in cells):
                skipped = skipped or (lineno, line.strip())
                continue  # a header line
            raise PatternError(f"{path}:{lineno}: bad point {line.strip()!r} ({exc})") from None
        if not (np.isfinite(x) and np.isfinite(y)):
            raise PatternError(f"{path}:{lineno}: point {line.strip()!r} is not finite")
        if (x, y) in line_of:
            raise PatternError(f"{path}:{lineno}: point {line.strip()!r} repeats line "
                               f"{line_of[(x, y)]}")
        line_of[(x, y)] = lineno
        pts.append((x, y))
    if not pts and skipped:
        raise PatternError(f"{path}: no line is a point x,y (line {skipped[0]}: "
                           f"{skipped[1]!r})")
    if len(pts) < 3:
        raise PatternError(f"{path}: need at least 3 points, got {len(pts)}")
    return np.array(pts, dtype=np.float64)


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


# ---------------------------------------------------------------------------- points


def outline_polylines(mask: np.ndarray) -> list[np.ndarray]:
    """Closed outlines of the mask in pixel coordinates, each (K, 2) float64 without the
    repeated end point: marching squares at level 0.5 on pixel centres (x + 0.5, y + 0.5),
    so a straight shape edge lies exactly on the pixel boundary."""
    import contourpy

    h, w = mask.shape
    z = np.zeros((h + 2, w + 2))
    z[1:-1, 1:-1] = mask
    x = np.arange(w + 2) - 0.5  # padded column j sits at pixel centre (j - 1) + 0.5
    y = np.arange(h + 2) - 0.5
    gen = contourpy.contour_generator(x, y, z, line_type=contourpy.LineType.Separate)
    out = []
    for line in gen.lines(0.5):
        line = np.asarray(line, dtype=np.float64)
        if len(line) > 1 and np.allclose(line[0], line[-1]):
            line = line[:-1]
        if len(line) >= 3:
            out.append(line)
    return out


def simplify_closed(poly: np.ndarray, tol: float) -> np.ndarray:
    """Douglas-Peucker on a closed polyline (K, 2); returns the kept corners, in order."""
    n = len(poly)
    if n <= 3:
        return poly
    # split at the two points farthest apart so that both halves are open polylines
    i0 = 0
    i1 = int(np.argmax(np.linalg.norm(poly - poly[0], axis=1)))
    keep = np.zeros(n, dtype=bool)
    keep[[i0, i1]] = True
    closed = np.vstack([poly, poly[:1]])
    stack = [(i0, i1), (i1, n)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        p, q = closed[a], closed[b]
        seg = closed[a + 1:b]
        d = q - p
        length = np.linalg.norm(d)
        if length == 0:
            dist = np.linalg.norm(seg - p, axis=1)
        else:
            dist = np.abs(d[0] * (seg[:, 1] - p[1]) - d[1] * (seg[:, 0] - p[0])) / length
        k = int(np.argmax(dist))
        if dist[k] > tol:
            m = a + 1 + k
            keep[m % n] = True
            stack += [(a, m), (m, b)]
    return poly[keep]


def drop_collinear(poly: np.ndarray) -> np.ndarray:
    """A closed polyline (K, 2) without the points that lie on the line of their neighbours."""
    prev, nxt = np.roll(poly, 1, axis=0), np.roll(poly, -1, axis=0)
    u, v = poly - prev, nxt - poly
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    keep = np.abs(cross) > 1e-9 * (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
    return poly[keep] if keep.sum() >= 3 else poly


def sharpen_corners(poly: np.ndarray, short: float = 1.5, long: float = 2.5) -> np.ndarray:
    """Replace each short chamfer side (< ``short`` px, what marching squares leaves at a
    sharp corner) between two long straight sides (>= ``long`` px) by the corner where
    those sides meet.  Staircases of a slanted edge (sides of about 1 px) are left alone."""
    pts = [np.asarray(c, dtype=np.float64) for c in drop_collinear(poly)]
    i = 0
    while len(pts) > 3 and i < len(pts):
        n = len(pts)
        a, p, q, b = pts[(i - 1) % n], pts[i], pts[(i + 1) % n], pts[(i + 2) % n]
        d1, d2 = p - a, b - q
        if (np.linalg.norm(q - p) < short and np.linalg.norm(d1) >= long
                and np.linalg.norm(d2) >= long):
            den = d1[0] * d2[1] - d1[1] * d2[0]
            if abs(den) > 1e-6 * np.linalg.norm(d1) * np.linalg.norm(d2):
                t = ((q - a)[0] * d2[1] - (q - a)[1] * d2[0]) / den
                corner = a + t * d1
                if np.linalg.norm(corner - p) < 2 * short:
                    pts[i] = corner
                    del pts[(i + 1) % n]
                    i = max(i - 1, 0)
                    continue
        i += 1
    return np.array(pts)


def resample_closed(corners: np.ndarray, spacing: float) -> np.ndarray:
    """Points along a closed polygon: its corners, and each side split evenly into pieces
    no longer than ``spacing``."""
    out = []
    for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        k = max(int(np.ceil(np.linalg.norm(b - a) / spacing)), 1)
        t = np.arange(k)[:, None] / k
        out.append(a + t * (b - a))
    return np.concatenate(out)


def outline_points(mask: np.ndarray, spacing: float) -> np.ndarray:
    """(K, 2) float64 pixel points on every outline of the shape, about ``spacing`` apart,
    within the image (a resampled outline along its border rounds to -4e-15)."""
    pts = []
    for line in outline_polylines(mask):
        corners = simplify_closed(sharpen_corners(line), OUTLINE_TOLERANCE)
        if len(corners) < 3:
            continue
        perimeter = np.linalg.norm(np.diff(np.vstack([corners, corners[:1]]), axis=0), axis=1)
        if perimeter.sum() < 3 * spacing:  # specks smaller than one triangle are dropped
            continue
        pts.append(resample_closed(corners, spacing))
    h, w = mask.shape
    return np.clip(np.concatenate(pts), 0.0, [w, h]) if pts else np.zeros((0, 2))


def interior_points(mask: np.ndarray, spacing: float) -> np.ndarray:
    """(K, 2) float64 points of a triangular lattice of the given spacing inside the shape,
    at least 0.6 spacing from its outline (so that no sliver triangles form there)."""
    from scipy.ndimage import distance_transform_edt

    h, w = mask.shape
    dist = distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1]
    dy = spacing * np.sqrt(3.0) / 2.0
    rows = np.arange(dy / 2, h, dy)
    pts = []
    for r, y in enumerate(rows):
        xs = np.arange(spacing / 2 + (spacing / 2 if r % 2 else 0.0), w, spacing)
        pts.append(np.stack([xs, np.full_like(xs, y)], axis=1))
    pts = np.concatenate(pts)
    i = np.clip(pts[:, 1].astype(np.int64), 0, h - 1)
    j = np.clip(pts[:, 0].astype(np.int64), 0, w - 1)
    return pts[dist[i, j] >= 0.6 * spacing]


def auto_points(mask: np.ndarray, spacing: float) -> np.ndarray:
    """Outline points plus interior lattice points, both at ``spacing`` pixels."""
    return np.concatenate([outline_points(mask, spacing), interior_points(mask, spacing)])


# ---------------------------------------------------------------------------- triangles


def delaunay(points: np.ndarray) -> np.ndarray:
    """(T, 3) int64 Delaunay triangles of (K, 2) points (scipy/Qhull), counter-clockwise
    in pixel coordinates (y down)."""
    from scipy.spatial import Delaunay, QhullError

    try:
        tri = Delaunay(points).simplices.astype(np.int64)
    except QhullError as exc:
        raise PatternError(f"cannot triangulate the points ({str(exc).splitlines()[0]}); "
                           "are they all on one line?") from None
    return tri


def inside_fraction(mask: np.ndarray, points: np.ndarray, triangles: np.ndarray,
                    n: int = 6) -> np.ndarray:
    """(T,) float64 fraction of sample points of each triangle that fall inside the mask.

    Samples are the barycentric grid of order ``n`` strictly inside the triangle
    ((n - 1)(n - 2) / 2 points: 10 for n = 6), looked up at the pixel they fall in.
    """
    ij = [(i, j) for i in range(1, n) for j in range(1, n) if i + j < n]
    w = np.array([(i / n, j / n, 1 - (i + j) / n) for i, j in ij])  # (S, 3)
    p = points[triangles]  # (T, 3, 2)
    s = np.einsum("sk,tkd->tsd", w, p)  # (T, S, 2)
    h, wd = mask.shape
    col = np.clip(np.floor(s[..., 0]).astype(np.int64), 0, wd - 1)
    row = np.clip(np.floor(s[..., 1]).astype(np.int64), 0, h - 1)
    inside = mask[row, col]
    outside_image = (s[..., 0] < 0) | (s[..., 0] > wd) | (s[..., 1] < 0) | (s[..., 1] > h)
    return (inside & ~outside_image).mean(axis=1)


def split_bowties(triangles: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """Give each fan of triangles around a vertex its own copy of the vertex.

    Removing triangles can leave two fans that touch only at one vertex (a non-manifold
    bow-tie); the copies make the sheet manifold (the fans are then joined only by
    their neighbours, as cut paper is).

    Returns:
        triangles (T, 3) int64 renumbered, and (N',) int64 the original vertex of each
        vertex.
    """
    corners_v = triangles.ravel()
    label = corner_fans(triangles)
    # one new vertex per (old vertex, fan label)
    pairs, new = np.unique(np.stack([corners_v, label], axis=1), axis=0, return_inverse=True)
    return new.reshape(-1, 3).astype(np.int64), pairs[:, 0].astype(np.int64)


def mesh_from_image(image: str | Path, points: np.ndarray | None = None, delete=(),
                    spacing: float | None = None, background=None,
                    tolerance: float = DEFAULT_COLOUR_TOLERANCE, width: float = 1.0,
                    auto_remove: bool = True, line_art: bool | None = None,
                    units: str = "") -> ImageMesh:
    """Build a Pattern from a texture image.

    Args:
        image: the image file; it becomes the pattern's texture.
        points: (K, 2) pixel coordinates (x right, y down), or None for automatic points.
        delete: indices of Delaunay triangles to remove (as numbered in ``delaunay``).
        spacing: automatic point spacing in pixels (default: the image's longer side / 24).
        background: RGB background colour (0..255), or None (alpha channel, or border colour).
        tolerance: colour distance above which a pixel differs from the background.
        width: the image's width in pattern units (rest = pixels * width / W).
        auto_remove: remove triangles outside the shape as the image shows it.
        line_art: mesh the paper inside the outermost ink outline (``line_art_paper``)
            instead of the ink; None: when the image looks like line art (never when the
            alpha channel gives the shape).
        units: the unit of ``width`` ("mm", ...), kept in the Pattern.
    """
    image = Path(image)
    rgba = load_image(image)
    h, w = rgba.shape[:2]
    mask, how = shape_mask(rgba, background, tolerance)
    notes = [f"shape from the {how}: {int(mask.sum())} of {mask.size} pixels"]
    if line_art is not False and how != "alpha channel":
        art = line_art_paper(rgba, mask)
        if art is not None:
            ink_mask = mask
            mask, ink = art
            notes.append(f"line art: the paper inside the outermost outline, to the middle "
                         f"of its ink ({ink:.2g} px wide): {int(mask.sum())} pixels")
            if points is None and auto_remove and not delete:
                return _mesh_line_art(image, rgba, ink_mask, mask, ink, spacing, width, units,
                                      notes)
        elif line_art:
            raise PatternError(f"{image}: not line art (no dark ink outline on a light "
                               "background found)")
    if not mask.any() and (auto_remove or points is None):
        raise PatternError(f"{image}: no shape found ({how}: every pixel is background)")
    if points is None:
        spacing = float(spacing or max(h, w) / 24.0)
        if spacing <= 0:
            raise PatternError(f"spacing must be > 0 pixels, got {spacing}")
        _check_point_count(image, float(mask.sum()), spacing)
        points = auto_points(mask, spacing)
        notes.append(f"placed {len(points)} points automatically at a spacing of "
                     f"{spacing:g} px")
        if len(points) < 3:
            raise PatternError(f"{image}: the shape is too small for a spacing of {spacing:g} px")
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 3:
        raise PatternError(f"points must be K x 2 with K >= 3, got shape {points.shape}")
    bad = np.flatnonzero((points[:, 0] < 0) | (points[:, 0] > w) | (points[:, 1] < 0)
                         | (points[:, 1] > h))
    if bad.size:
        raise PatternError(f"point {bad[0]} {points[bad[0]].tolist()} lies outside the "
                           f"{w} x {h} image")
    _, first = np.unique(points, axis=0, return_index=True)
    if len(first) < len(points):
        dup = sorted(set(range(len(points))) - set(first.tolist()))
        raise PatternError(f"point {dup[0]} {points[dup[0]].tolist()} repeats an earlier point "
                           f"({len(dup)} repeated point(s))")
    tri = delaunay(points)
    kept = np.ones(len(tri), dtype=bool)
    delete = [int(d) for d in delete]
    for d in delete:
        if not 0 <= d < len(tri):
            raise PatternError(f"--delete {d}: the triangulation has triangles 0..{len(tri) - 1}")
    kept[delete] = False
    frac = inside_fraction(mask, points, tri)
    if auto_remove:
        outside = frac < KEEP_FRACTION
        notes.append(f"removed {int((outside & kept).sum())} triangles outside the shape "
                     f"and {len(delete)} listed")
        kept &= ~outside
    straddle = np.flatnonzero(kept & (frac > 0.1) & (frac < 0.9))
    if straddle.size:
        notes.append(f"warning: {straddle.size} kept triangles lie partly outside the shape "
                     f"(e.g. {', '.join(map(str, straddle[:5]))}): add points along the outline "
                     "there, or --delete them")
    # drop Delaunay slivers on straight outlines (collinear points): zero area
    p = points[tri]
    area2 = np.abs((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                   - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    longest = np.max([np.sum((p[:, a] - p[:, b]) ** 2, axis=1)
                      for a, b in ((0, 1), (1, 2), (2, 0))], axis=0)
    kept &= area2 > 1e-9 * longest
    if not kept.any():
        raise PatternError(f"{image}: every triangle was removed (no triangle lies mostly "
                           "inside the shape)")
    sub = tri[kept]
    used = np.unique(sub)
    remap = np.full(len(points), -1, np.int64)
    remap[used] = np.arange(len(used))
    sub, origin = split_bowties(remap[sub], len(used))
    pix = points[used][origin]
    if len(origin) > len(used):
        notes.append(f"split {len(origin) - len(used)} vertices where pieces touched at a point")
    scale = float(width) / w
    rest = np.stack([pix[:, 0] * scale, (h - pix[:, 1]) * scale], axis=1)
    uv = np.stack([pix[:, 0] / w, 1.0 - pix[:, 1] / h], axis=1)
    # Qhull does not promise one winding, and y flips between pixels and rest: make
    # every triangle counter-clockwise in rest coordinates (the printed side faces +z)
    q = rest[sub]
    signed = ((q[:, 1, 0] - q[:, 0, 0]) * (q[:, 2, 1] - q[:, 0, 1])
              - (q[:, 1, 1] - q[:, 0, 1]) * (q[:, 2, 0] - q[:, 0, 0]))
    sub = np.where((signed < 0)[:, None], sub[:, [0, 2, 1]], sub)
    pattern = Pattern.from_arrays(rest, sub, uv, texture=image, source=str(image))
    if units:
        import dataclasses

        pattern = dataclasses.replace(pattern, units=units)
    return ImageMesh(pattern, points, tri, kept, frac, mask, scale, notes)


# ---------------------------------------------------------------------------- output


def write_textured_obj(path: str | Path, pattern: Pattern) -> Path:
    """Write a pattern as OBJ (v x y 0, vt, f v/vt) with an MTL file naming its texture
    (``map_Kd``, relative to the OBJ), so that ``load_pattern`` finds the image again."""
    from paperpbd.pattern.io import atomic_write

    path = Path(path)
    if path.suffix.lower() != ".obj":
        raise PatternError(f"{path}: the pattern is written as OBJ (with an MTL file for its "
                           f"texture); use a .obj name")
    lines = [f"# paperpbd pattern from {pattern.source}"]
    if pattern.units:
        lines.append(f"# paperpbd units: {pattern.units}")
    if pattern.texture is not None:
        mtl = path.with_suffix(".mtl")
        tex = os.path.relpath(Path(pattern.texture).resolve(), path.parent.resolve())
        if any(c.isspace() for c in tex):
            raise PatternError(f"{pattern.texture}: an OBJ material cannot name a texture path "
                               "with spaces; move or rename the image")
        atomic_write(mtl, lambda tmp: tmp.write_text(
            f"newmtl paper\nKa 1 1 1\nKd 1 1 1\nmap_Kd {tex}\n"))
        lines += [f"mtllib {mtl.name}", "usemtl paper"]
    lines += [f"v {x:.9g} {y:.9g} 0" for x, y in pattern.rest]
    lines += [f"vt {u:.9g} {v:.9g}" for u, v in pattern.uv]
    lines += [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in pattern.triangles + 1]
    text = "\n".join(lines) + "\n"
    return atomic_write(path, lambda tmp: tmp.write_text(text))


def preview(path: str | Path, result: ImageMesh, labels: bool = True) -> Path:
    """A PNG of the image with the Delaunay triangles over it: kept ones green, removed
    ones red, each labelled with its index (the numbers ``--delete`` takes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from paperpbd.pattern.io import atomic_write

    img = load_image(result.pattern.texture)
    h, w = img.shape[:2]
    fig, ax = plt.subplots(figsize=(8, 8 * h / w), dpi=100)
    ax.imshow(img, extent=(0, w, h, 0))
    p, t = result.points, result.delaunay
    for keep, colour in ((True, "tab:green"), (False, "tab:red")):
        sel = t[result.kept == keep]
        if len(sel):
            ax.triplot(p[:, 0], p[:, 1], sel, color=colour, lw=0.7)
    if labels and len(t) <= 2000:
        c = p[t].mean(axis=1)
        for k, (x, y) in enumerate(c):
            ax.text(x, y, str(k), fontsize=5, ha="center", va="center",
                    color="darkgreen" if result.kept[k] else "darkred")
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_title(f"{len(t)} Delaunay triangles: {int(result.kept.sum())} kept (green), "
                 f"{int((~result.kept).sum())} removed (red)", fontsize=9)
    fig.tight_layout()
    out = atomic_write(Path(path), lambda tmp: fig.savefig(tmp, format="png"))
    plt.close(fig)
    return out

"""Pictures of a sheet with pyvista: plotter set-up, the textured sheet, handles,
a fixed camera, screenshots and GIFs, and frame-by-frame playback of a scene.

The sheet is drawn as two actors over the same points: the front (the printed side,
the side the pattern's counter-clockwise triangles face) carries the texture and
culls back faces; the back is plain paper colour and culls front faces.  With the
strain colour map on, one actor shows log10 edge strain (per triangle, the largest
of its three edges) on both sides, with a fixed-range colour bar so frames do not
flicker.  Works off-screen without a display (pyvista picks EGL / OSMesa itself).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from paperpbd.core.geometry import edge_lengths, edge_strain, face_normals
from paperpbd.errors import PaperpbdError
from paperpbd.progress import count_frames  # noqa: F401 - re-exported
from paperpbd.render.view import View

#: plain paper colour of the back side (RGB in [0, 1])
PAPER_COLOUR = (0.96, 0.94, 0.88)
#: front colour when a pattern has no texture image
FRONT_COLOUR = (0.99, 0.97, 0.93)
BACKGROUND = (0.80, 0.84, 0.90)
HANDLE_COLOUR = (1.0, 0.45, 0.05)
#: handle sphere radius, relative to the sheet size
HANDLE_RADIUS = 0.012
#: automatic camera: the framed points span this share of the limiting side of the view
FILL = 0.9
#: with the strain map on, the sheet is framed in this part of the window (x0, y0, x1, y1),
#: and the colour bar stands right of it
STRAIN_FRAME = (0.0, 0.0, 0.80, 1.0)
#: colours a GIF's palette always holds exactly (a median-cut palette of a frame where the
#: handles are a few pixels would blend them into pink or brown)
GIF_KEEP_COLOURS = (HANDLE_COLOUR, BACKGROUND)


class RenderError(PaperpbdError):
    """A picture cannot be made (unreadable texture, no writable output, ...)."""


def _pv():
    import pyvista as pv

    return pv


# ---------------------------------------------------------------------------- geometry


def triangle_strain(rest: np.ndarray, triangles: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """(M,) float64: the largest edge strain | |x_i - x_j| - L_ij | / L_ij of each triangle.

    Args:
        rest: (N, 2) float64 rest coordinates.
        triangles: (M, 3) int64.
        positions: (N, 3) float64 deformed coordinates.
    """
    sides = [triangles[:, [a, b]] for a, b in ((0, 1), (1, 2), (2, 0))]
    return np.maximum.reduce([edge_strain(positions, e, edge_lengths(rest, e)) for e in sides])


def auto_camera(points: np.ndarray, view: View, aspect: float,
                frame: tuple[float, float, float, float] = (0.0, 0.0, 1.0, 1.0)) -> tuple:
    """A camera (position, focal point, up) looking along ``-view.direction`` that frames
    ``points`` tightly and centred: their projection spans ``FILL`` of the limiting side.

    Args:
        points: (K, 3) float64 points to frame (a sheet's vertices, or box corners).
        view: ``view.direction`` is the eye direction from the focal point.
        aspect: window width / height.
        frame: (x0, y0, x1, y1), the part of the window (fractions, y up) the points are
            centred in (the strain map keeps the right edge for its colour bar).
    """
    points = np.asarray(points, dtype=np.float64)
    if len(points) > 20000:  # the fit needs the silhouette only; a spread sample is enough
        points = points[:: len(points) // 20000 + 1]
    d = np.asarray(view.direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    up = np.array([0.0, 0.0, 1.0])
    if np.linalg.norm(np.cross(up, d)) < 1e-6:
        up = np.array([0.0, 1.0, 0.0])
    right = np.cross(up, d)
    right /= np.linalg.norm(right)
    cam_up = np.cross(d, right)
    x0, y0, x1, y1 = frame
    # pyvista's view angle is 30 degrees (vertical); the sub-frame's half-extents in tan units
    tv = np.tan(np.radians(15.0))
    th = tv * aspect
    half_x, half_y = (x1 - x0) * th * FILL, (y1 - y0) * tv * FILL
    off_x, off_y = (x0 + x1 - 1.0) * th, (y0 + y1 - 1.0) * tv  # sub-frame centre offset
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    scale = max(float(np.linalg.norm(hi - lo)), 1e-9)
    dist = scale
    for _ in range(4):  # distance for the extents, then centre the projection; repeat
        q = points - centre
        x, y, z = q @ right, q @ cam_up, q @ d
        dist = float(max(np.max(z + np.abs(x) / half_x), np.max(z + np.abs(y) / half_y),
                         1e-6 * scale))
        depth = dist - z
        sx, sy = x / depth, y / depth  # tangent of each point's angle from the axis
        mx, my = 0.5 * (sx.min() + sx.max()), 0.5 * (sy.min() + sy.max())
        centre = centre + (mx * right + my * cam_up) * float(np.mean(depth))
        dist = float(max(np.max((points - centre) @ d + np.abs((points - centre) @ right)
                                / half_x),
                         np.max((points - centre) @ d + np.abs((points - centre) @ cam_up)
                                / half_y)))
    # move the focal point so that the points' centre lands on the sub-frame's centre
    focal = centre - dist * (off_x * right + off_y * cam_up)
    eye = focal + dist * d
    return (tuple(eye), tuple(focal), tuple(cam_up))


def box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(8, 3) corners of the box [lo, hi]."""
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def scene_points(rest: np.ndarray) -> np.ndarray:
    """(8, 3) points a scene's fixed camera frames: the flat pattern's box, lifted by half its
    size (the sheet rises out of its plane as it is assembled)."""
    lo, hi = rest.min(axis=0), rest.max(axis=0)
    size = float(np.linalg.norm(hi - lo))
    z = (0.0, 0.45 * size)
    return np.array([[x, y, zz] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for zz in z])


def load_texture_image(path: Path) -> np.ndarray:
    """(H, W, 3 or 4) uint8 pixels of an image file (row 0 at the top)."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            im = im.convert("RGBA" if "A" in im.getbands() else "RGB")
            return np.asarray(im).copy()
    except (OSError, ValueError) as exc:
        raise RenderError(f"{path}: cannot read texture image ({exc})") from None


# ---------------------------------------------------------------------------- plotter


def make_plotter(view: View, off_screen: bool = True, window_size=None):
    """A pyvista Plotter with the project's background and lights."""
    pv = _pv()
    if off_screen and not os.environ.get("DISPLAY"):
        # VTK tries X before EGL and logs a warning when there is no X server; the
        # off-screen render works, so the warning only alarms the user
        import vtk

        vtk.vtkLogger.SetStderrVerbosity(vtk.vtkLogger.VERBOSITY_ERROR)
    plotter = pv.Plotter(off_screen=off_screen, window_size=list(window_size or view.window_size))
    plotter.ren_win.SetMultiSamples(int(view.multi_samples))
    plotter.set_background(BACKGROUND)
    return plotter


#: neighbouring triangles meeting at more than this angle (degrees) are lit as two
#: faces with an edge between them (a fold); below it, as one smooth surface (paper
#: bending over a few triangles).  VTK's own feature angle.
FEATURE_ANGLE = 30.0


class CornerNormals:
    """Smooth shading that keeps folds sharp: the normal at each corner of each triangle
    (``(3 M, 3)``, corners in the triangles' order) is the area-weighted normal of the
    triangles around its vertex that reach it across edges folded less than
    FEATURE_ANGLE.  With one normal a vertex, a cube net folded up was lit as a pillow:
    each face shaded from its middle to its edges, where its normals turned to the
    neighbouring face's."""

    def __init__(self, triangles: np.ndarray):
        tri = np.asarray(triangles, np.int64)
        m = len(tri)
        n = int(tri.max()) + 1 if m else 0
        # each triangle side once: its two corners, and the key of its vertex pair
        k0 = np.arange(3 * m, dtype=np.int64)
        k1 = (k0 // 3) * 3 + (k0 % 3 + 1) % 3
        a, b = tri.ravel()[k0], tri.ravel()[k1]
        key = np.minimum(a, b) * n + np.maximum(a, b)
        order = np.argsort(key, kind="stable")
        same = np.flatnonzero(key[order][1:] == key[order][:-1])
        s, t = order[same], order[same + 1]  # the two sides of an interior edge
        self.edge_key, self.n_vertices = key[order][same], n
        direct = a[s] == a[t]  # the two sides run the same way (an inconsistent mesh)
        self._pairs = np.stack([np.r_[k0[s], k1[s]],
                                np.r_[np.where(direct, k0[t], k1[t]),
                                      np.where(direct, k1[t], k0[t])]])
        self._tri_a, self._tri_b = s // 3, t // 3
        self.triangles = tri

    def __call__(self, positions: np.ndarray, fn: np.ndarray | None = None) -> np.ndarray:
        """``fn``: the area-weighted face normals at ``positions``, where the caller has
        them."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        fn = face_normals(self.triangles, positions) if fn is None else fn
        size = np.linalg.norm(fn, axis=1)
        unit = fn / np.where(size > 0, size, 1.0)[:, None]
        smooth = (unit[self._tri_a] * unit[self._tri_b]).sum(1) \
            >= np.cos(np.radians(FEATURE_ANGLE))
        keep = np.r_[smooth, smooth]
        corners = 3 * len(self.triangles)
        i, j = self._pairs[0, keep], self._pairs[1, keep]
        graph = coo_matrix((np.ones(i.size), (i, j)), shape=(corners, corners))
        _, group = connected_components(graph, directed=False)
        total = np.zeros((group.max() + 1 if corners else 0, 3))
        np.add.at(total, group, np.repeat(fn, 3, axis=0))
        out = total[group]
        norm = np.linalg.norm(out, axis=1, keepdims=True)
        return out / np.where(norm > 0, norm, 1.0)


#: a fold closed past this (degrees) has its two layers drawn apart ...
FLAT_FOLD = 175.0
#: ... each moved by this fraction of the sheet size along its normal
LAYER_GAP = 1e-3


class FlatLayers:
    """Offsets that draw the layers of a sheet folded flat apart: a fold at 180 degrees
    lays them in one plane, where the depth test picks either in speckles.  Each flat
    region (triangles joined across edges bent under FEATURE_ANGLE) next to a fold
    closed past FLAT_FOLD moves LAYER_GAP of the sheet size away from the side that fold
    closes onto: a valley brings the printed sides together, so its layers move along
    their backs; a mountain's along their printed sides.  A region next to both (a
    zigzag's middle layer) stays where it is, between the two.  The fold's direction
    comes from the pattern (``folds``: vertex pairs and +1 valley / -1 mountain): at
    exactly 180 degrees the geometry no longer tells."""

    def __init__(self, normals: CornerNormals, folds: np.ndarray, signs: np.ndarray):
        folds = np.sort(np.asarray(folds, np.int64).reshape(-1, 2), axis=1)
        n = normals.n_vertices
        key = folds[:, 0] * n + folds[:, 1]
        at = np.searchsorted(normals.edge_key, key)
        at = np.minimum(at, max(len(normals.edge_key) - 1, 0))
        hit = (len(normals.edge_key) > 0) & (normals.edge_key[at] == key) \
            & (np.asarray(signs) != 0)
        self._edges = at[hit]  # interior edges (CornerNormals' pairs) that are folds
        self._signs = np.sign(np.asarray(signs, np.float64)[hit])
        self._normals = normals

    def __call__(self, unit: np.ndarray, gap: float) -> np.ndarray | None:
        """(M, 3) offsets of the triangles for unit face normals ``unit`` (M, 3), or None
        where no fold is closed flat."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        a, b = self._normals._tri_a, self._normals._tri_b
        dots = (unit[a] * unit[b]).sum(1)
        flat = dots[self._edges] < np.cos(np.radians(FLAT_FOLD))
        if not flat.any():
            return None
        m = len(unit)
        smooth = dots >= np.cos(np.radians(FEATURE_ANGLE))
        graph = coo_matrix((np.ones(int(smooth.sum())), (a[smooth], b[smooth])), shape=(m, m))
        count, region = connected_components(graph, directed=False)
        edges, signs = self._edges[flat], self._signs[flat]
        valley, mountain = np.zeros(count, bool), np.zeros(count, bool)
        for side in (a, b):
            valley[region[side[edges[signs > 0]]]] = True
            mountain[region[side[edges[signs < 0]]]] = True
        move = np.where(valley & ~mountain, -1.0, np.where(mountain & ~valley, 1.0, 0.0))
        return (gap * move[region])[:, None] * unit


class SheetView:
    """A sheet on a plotter, updated in place frame by frame.

    Args:
        plotter: a pyvista Plotter.
        triangles: (M, 3) int64, counter-clockwise on the printed side.
        uv: (N, 2) float64 texture coordinates.
        texture: the printed design image (path), or None for a plain front.
        rest: (N, 2) float64 rest coordinates (needed for the strain colour map).
        view: strain map on/off and its range.
        size: the sheet size (handle radius scale).
        folds: the pattern's folds, ((F, 2) vertex pairs, (F,) +1 valley / -1 mountain),
            whose layers are drawn apart where they are closed flat (FlatLayers).
    """

    def __init__(self, plotter, triangles: np.ndarray, uv: np.ndarray, positions: np.ndarray,
                 texture: Path | None = None, rest: np.ndarray | None = None,
                 view: View | None = None, size: float | None = None,
                 folds: tuple[np.ndarray, np.ndarray] | None = None):
        pv = _pv()
        view = view or View()
        self.plotter = plotter
        self.triangles = np.ascontiguousarray(triangles, dtype=np.int64)
        self.rest = None if rest is None else np.asarray(rest, dtype=np.float64)
        self.view = view
        positions = np.asarray(positions, dtype=np.float64)
        self.size = float(size if size is not None else
                          np.linalg.norm(np.ptp(positions, axis=0)) or 1.0)
        # a point for each corner of each triangle, so that a fold shows as an edge
        self._normals = CornerNormals(self.triangles)
        self._layers = None if folds is None or not len(folds[0]) else \
            FlatLayers(self._normals, *folds)
        corners = self.triangles.ravel()
        own = np.arange(corners.size, dtype=np.int64).reshape(-1, 3)
        faces = np.hstack([np.full((len(own), 1), 3, np.int64), own])
        fn = face_normals(self.triangles, positions)
        self.mesh = pv.PolyData(self._corner_points(positions, fn), faces.ravel())
        self.mesh.active_texture_coordinates = np.asarray(uv, dtype=np.float64)[corners]
        self.mesh.point_data["Normals"] = self._normals(positions, fn)
        self.mesh.point_data.active_normals_name = "Normals"
        shading = dict(ambient=0.35, diffuse=0.65, specular=0.05)
        self.strain_on = bool(view.strain) and self.rest is not None
        if self.strain_on:
            lo, hi = np.log10(view.strain_range)
            self.mesh.cell_data["log10 strain"] = self._log_strain(positions)
            self.front = plotter.add_mesh(
                self.mesh, scalars="log10 strain", cmap="viridis", clim=(lo, hi),
                show_scalar_bar=False, **shading)
            # the bar stands in the strip right of STRAIN_FRAME (the camera keeps the sheet
            # left of it); its title is a separate text above it, clear of the top label
            bar = plotter.add_scalar_bar("", n_labels=int(hi - lo) + 1, fmt="%.0f",
                                         color="black", vertical=True,
                                         position_x=STRAIN_FRAME[2] + 0.02, position_y=0.12,
                                         height=0.68, width=0.06, label_font_size=14)
            bar.SetTitle("")
            w, h = plotter.window_size
            plotter.add_text("log10 strain", position=(int((STRAIN_FRAME[2] + 0.0) * w),
                                                       int(0.86 * h)),
                             font_size=10, color="black")
            self.back = None
        else:
            tex = None
            if texture is not None:
                tex = pv.Texture(load_texture_image(Path(texture)))
                tex.interpolate = True  # bilinear, and mipmaps so that a sheet seen far off
                tex.mipmap = True  # or edge-on does not shimmer with broken grid lines
            self.front = plotter.add_mesh(self.mesh, texture=tex, culling="back",
                                          color=None if tex is not None else FRONT_COLOUR,
                                          **shading)
            self.back = plotter.add_mesh(self.mesh, color=PAPER_COLOUR, culling="front",
                                         **shading)
        # smooth: lighting interpolated from the vertex normals (no facet bands on a curved
        # sheet); flat: one normal a triangle, which shows the mesh
        for actor in (self.front, self.back):
            if actor is not None:
                actor.prop.interpolation = "flat" if getattr(view, "shading", "smooth") == \
                    "flat" else "gouraud"
        self._sphere = pv.Sphere(radius=HANDLE_RADIUS * self.size, theta_resolution=16,
                                 phi_resolution=12)
        self.handles = pv.PolyData(self._sphere.points.copy(), self._sphere.faces.copy())
        self.handle_actor = plotter.add_mesh(self.handles, color=HANDLE_COLOUR, ambient=0.3)
        self.handle_actor.SetVisibility(False)

    def _corner_points(self, positions: np.ndarray, fn: np.ndarray) -> np.ndarray:
        """(3 M, 3): each triangle's corners, the layers of flat folds drawn apart (fn: the
        area-weighted face normals)."""
        points = positions[self.triangles.ravel()]
        if self._layers is not None:
            norm = np.linalg.norm(fn, axis=1, keepdims=True)
            offset = self._layers(fn / np.where(norm > 0, norm, 1.0), LAYER_GAP * self.size)
            if offset is not None:
                points += np.repeat(offset, 3, axis=0)
        return points

    def _log_strain(self, positions: np.ndarray) -> np.ndarray:
        s = triangle_strain(self.rest, self.triangles, positions)
        return np.log10(np.maximum(s, 1e-300))

    def update(self, positions: np.ndarray, grabbed=()) -> None:
        """Move the sheet to ``positions`` (N, 3) and draw handles on the ``grabbed`` vertices."""
        positions = np.asarray(positions, dtype=np.float64)
        fn = face_normals(self.triangles, positions)
        self.mesh.points[:] = self._corner_points(positions, fn)
        self.mesh.point_data["Normals"][:] = self._normals(positions, fn)
        self.mesh.GetPointData().GetNormals().Modified()
        if self.strain_on:
            self.mesh.cell_data["log10 strain"][:] = self._log_strain(positions)
            # an in-place write does not bump the VTK array's time stamp; the mapper would
            # keep the old colours
            self.mesh.GetCellData().GetArray("log10 strain").Modified()
        self.mesh.Modified()
        self.set_handles(positions[np.asarray(grabbed, dtype=np.int64)])
        # the camera stays fixed, but near/far planes must follow the sheet or it is clipped
        self.plotter.renderer.ResetCameraClippingRange()

    def set_handles(self, centres: np.ndarray) -> None:
        """Draw one sphere at each of ``centres`` (K, 3)."""
        if len(centres) == 0:
            self.handle_actor.SetVisibility(False)
            return
        k = len(centres)
        pts = (self._sphere.points[None, :, :] + centres[:, None, :]).reshape(-1, 3)
        f = self._sphere.faces.reshape(-1, 4).copy()
        n = self._sphere.n_points
        faces = np.concatenate([f + np.array([0, n, n, n]) * i for i in range(k)])
        self.handles.copy_from(_pv().PolyData(pts, faces.ravel()))
        self.handle_actor.SetVisibility(True)

    def set_camera(self, camera: tuple) -> None:
        self.plotter.camera_position = [camera[0], camera[1], camera[2]]
        self.plotter.reset_camera_clipping_range()


def sheet_view_for(plotter, pattern, positions: np.ndarray, view: View,
                   camera_points: np.ndarray | None = None) -> SheetView:
    """A SheetView of a Pattern, with the view's camera (or an automatic, fixed one)."""
    sv = SheetView(plotter, pattern.triangles, pattern.uv, positions, pattern.texture,
                   pattern.rest, view, pattern.size, pattern_folds(pattern))
    pts = scene_points(pattern.rest) if camera_points is None else camera_points
    sv.set_camera(view.camera or camera_for(pts, view, sv.strain_on))
    return sv


def pattern_folds(pattern) -> tuple[np.ndarray, np.ndarray]:
    """(vertex pairs, +1 valley / -1 mountain) of a pattern's signed creases."""
    cr = pattern.creases
    sign = np.where(cr.assignment == "V", 1.0, np.where(cr.assignment == "M", -1.0, 0.0))
    sign = np.where(np.asarray(cr.angle) == 0, 0.0, sign)  # held flat: no fold
    return np.asarray(cr.edges, np.int64).reshape(-1, 2), sign


def camera_for(points: np.ndarray, view: View, strain: bool = False) -> tuple:
    """The automatic camera for ``points`` (K, 3) in this view's window (left of the colour
    bar when the strain map is on)."""
    w, h = view.window_size
    frame = STRAIN_FRAME if strain else (0.0, 0.0, 1.0, 1.0)
    return auto_camera(points, view, w / h, frame)


# ---------------------------------------------------------------------------- outputs


def screenshot(plotter) -> np.ndarray:
    """(H, W, 3) uint8 of what the plotter shows now (rendered first: pyvista's screenshot
    can return the previous frame's buffer when only array contents changed)."""
    plotter.render()
    return plotter.screenshot(return_img=True)


def save_png(path: Path, image: np.ndarray) -> Path:
    from PIL import Image

    from paperpbd.pattern.io import atomic_write

    return atomic_write(path, lambda tmp: Image.fromarray(image).save(tmp, format="PNG"))


def _keep_colours() -> list[tuple[int, int, int]]:
    """The exact colours every GIF palette holds: the handle colour in the shades its
    lighting gives it (darker on the shadow side, up to saturated on the lit side) and the
    background."""
    out = []
    for k in (*np.linspace(0.3, 1.0, 8), 1.1, 1.2, 1.3):  # 1.0: the colour itself
        out.append(tuple(int(round(min(255.0, 255.0 * c * k))) for c in HANDLE_COLOUR))
    out.append(tuple(int(round(255.0 * c)) for c in BACKGROUND))
    return out


def gif_frame(im, colours: int = 128):
    """A "P" image for a GIF: a median-cut palette of the frame's own colours, plus the
    exact colours of ``_keep_colours`` (so the orange handles stay orange), no dithering."""
    from PIL import Image

    keep = _keep_colours()
    n = colours - len(keep)
    q = im.convert("RGB").quantize(colors=n, method=Image.Quantize.MEDIANCUT)
    palette = q.getpalette()[: 3 * n]
    palette += [0] * (3 * n - len(palette))
    palette += [c for rgb in keep for c in rgb]
    holder = Image.new("P", (1, 1))
    holder.putpalette(palette)
    return im.convert("RGB").quantize(palette=holder, dither=Image.Dither.NONE)


class GifWriter:
    """Collects frames and writes an animated GIF (Pillow) on close.

    pyvista's ``open_gif`` needs imageio, which is not a dependency; Pillow comes with
    pyvista.  Frames are quantised as they arrive (``gif_frame``: their own colours plus
    the exact handle colours) so that memory stays small.
    """

    def __init__(self, path: Path, fps: float = 15.0, max_width: int | None = None):
        self.path = Path(path)
        self.duration = int(round(1000.0 / fps))
        self.max_width = max_width
        self.frames = []

    def add(self, image: np.ndarray) -> None:
        from PIL import Image

        im = Image.fromarray(image)
        if self.max_width and im.width > self.max_width:
            im = im.resize((self.max_width, round(im.height * self.max_width / im.width)),
                           Image.LANCZOS)
        self.frames.append(gif_frame(im))

    def close(self, hold_last_s: float = 1.0) -> Path | None:
        from paperpbd.pattern.io import atomic_write

        if not self.frames:
            return None
        first, rest = self.frames[0], self.frames[1:]
        durations = [self.duration] * len(self.frames)
        durations[-1] = max(self.duration, int(hold_last_s * 1000))  # pause on the result
        return atomic_write(self.path, lambda tmp: first.save(
            tmp, format="GIF", save_all=True, append_images=rest, duration=durations, loop=0,
            optimize=False, disposal=1))


# ---------------------------------------------------------------------------- playback


def scene_view(scene) -> View:
    """The scene's ``view`` section, or the defaults."""
    return scene.extras.get("view") or View()


def fit_camera(scene, view: View) -> tuple:
    """A fixed camera that frames every frame of the scene: the scene is played once
    without pictures and the camera is fitted to the box around all its frames."""
    from paperpbd.scene import run_scene

    box = _Box(scene.sheet.flat_positions())
    run_scene(scene, on_frame=lambda sim: box.add(sim.positions))
    return camera_for(box.corners(), view, bool(view.strain))


class _Box:
    """The union of the bounding boxes of every set of positions added (the played
    frames), kept as their corners: tighter than one box around everything, since a
    sheet that rolls up leaves the space its flat start spanned."""

    def __init__(self, positions: np.ndarray):
        self._corners = [box_corners(positions.min(axis=0), positions.max(axis=0))]

    def add(self, positions: np.ndarray) -> None:
        self._corners.append(box_corners(positions.min(axis=0), positions.max(axis=0)))

    def corners(self) -> np.ndarray:
        """(8 K, 3) the corners of the K boxes."""
        return np.concatenate(self._corners)


@dataclass
class PlaybackStats:
    """What playing a scene cost: frames, and seconds spent solving and rendering."""

    frames: int = 0
    frames_written: int = 0
    solve_time: float = 0.0
    render_time: float = 0.0
    files: list[Path] = field(default_factory=list)
    metrics: dict = field(default_factory=dict)

    @property
    def solve_fps(self) -> float:
        return self.frames / self.solve_time if self.solve_time > 0 else float("inf")

    @property
    def render_fps(self) -> float:
        return self.frames / self.render_time if self.render_time > 0 else float("inf")


def play_scene(scene, screenshots: Path | None = None, every: int = 1, gif: Path | None = None,
               gif_fps: float = 15.0, gif_width: int | None = None, progress: bool = True,
               view: View | None = None, plotter=None, fit: bool = True,
               on_image: Callable[[int, np.ndarray], None] | None = None) -> PlaybackStats:
    """Play a scene's steps frame by frame off-screen, as the window would, writing frames.

    The scene is solved first (the frames to draw are kept), then drawn: so the fixed
    camera can frame the whole motion without solving twice.

    Args:
        scene: a loaded ``Scene``.
        screenshots: folder for ``frame_00000.png`` ... (every ``every``-th frame, the first
            and the last always), or None.
        gif: animated GIF of the same frames, or None.
        view: overrides the scene's ``view`` section.
        plotter: an existing plotter to draw on (default: a new off-screen one).
        fit: without a camera in the view, fix the camera on the box around every played
            frame (True), or on the flat pattern's box raised by half its size (False, the
            live window's camera).
        progress: tqdm bars (solving, then drawing) on stderr when it is a terminal.
        on_image: called with (frame number, (H, W, 3) uint8) for every rendered frame.
    Returns:
        PlaybackStats with the solve and render times measured separately.
    """
    from tqdm import tqdm

    from paperpbd.progress import FrameBar
    from paperpbd.scene import run_scene

    if every < 1:
        raise RenderError(f"--every must be >= 1, got {every}")
    view = view or scene_view(scene)
    wants = screenshots is not None or gif is not None or on_image is not None
    flat = scene.sheet.flat_positions()
    box = _Box(flat)
    kept: list[tuple[int, np.ndarray, np.ndarray]] = [(0, flat, np.zeros(0, np.int64))]
    stats = PlaybackStats()

    def on_frame(sim) -> None:
        stats.frames += 1
        box.add(sim.positions)
        if not wants or stats.frames % every == 0:
            kept.append((stats.frames, sim.positions.copy(), sim.control.grabbed.copy()))

    with FrameBar(scene, enabled=progress, label="solving") as bar:
        run = run_scene(scene, on_frame=lambda sim: (on_frame(sim), bar(sim)))
    if kept[-1][0] != stats.frames:  # the last frame always
        kept.append((stats.frames, run.sim.positions.copy(), run.sim.control.grabbed.copy()))
    stats.solve_time = run.sim.solve_time
    stats.metrics = run.metrics()

    if view.camera is None:
        import dataclasses

        pts = box.corners() if fit else scene_points(scene.pattern.rest)
        view = dataclasses.replace(view, camera=camera_for(pts, view, bool(view.strain)))
    own = plotter is None
    plotter = plotter or make_plotter(view)
    try:
        sv = sheet_view_for(plotter, scene.pattern, flat, view)
        if screenshots is not None:
            screenshots = Path(screenshots)
            screenshots.mkdir(parents=True, exist_ok=True)
        writer = GifWriter(gif, gif_fps, gif_width) if gif is not None else None
        if own or plotter.off_screen:
            screenshot(plotter)  # the first picture sets the pipeline up
        stream = sys.stderr
        draw_bar = tqdm(total=len(kept), desc="drawing", unit="frame", file=stream,
                        leave=False, dynamic_ncols=True,
                        disable=not (progress and stream.isatty()))
        with draw_bar:
            for frame, positions, grabbed in kept:
                t0 = time.perf_counter()
                sv.update(positions, grabbed)
                if wants:
                    img = screenshot(plotter)
                    if screenshots is not None:
                        stats.files.append(save_png(screenshots / f"frame_{frame:05d}.png", img))
                    if writer is not None:
                        writer.add(img)
                    if on_image is not None:
                        on_image(frame, img)
                    stats.frames_written += 1
                else:
                    plotter.render()
                stats.render_time += time.perf_counter() - t0
                draw_bar.update(1)
        if writer is not None:
            out = writer.close()
            if out is not None:
                stats.files.append(out)
    finally:
        if own:
            plotter.close()
    return stats


# ---------------------------------------------------------------------------- stills


@dataclass
class SheetPicture:
    """What one still shows: a sheet's triangles, UVs and positions, and optionally its
    rest coordinates (strain map), texture and grabbed vertices."""

    triangles: np.ndarray  # (M, 3) int64
    uv: np.ndarray  # (N, 2) float64
    positions: np.ndarray  # (N, 3) float64
    rest: np.ndarray | None = None  # (N, 2) float64
    texture: Path | None = None
    grabbed: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    source: str = "<sheet>"
    folds: tuple[np.ndarray, np.ndarray] | None = None  # pattern_folds


def picture_of_pattern(pattern, positions: np.ndarray | None = None, grabbed=()) -> SheetPicture:
    """A still of a Pattern: flat (z = 0) unless ``positions`` (N, 3) are given."""
    if positions is None:
        positions = np.column_stack([pattern.rest, np.zeros(pattern.n_vertices)])
    return SheetPicture(pattern.triangles, pattern.uv, np.asarray(positions, np.float64),
                        pattern.rest, pattern.texture, np.asarray(grabbed, np.int64),
                        pattern.source, pattern_folds(pattern))


def _has_rest_data(path: Path) -> bool:
    """A ``run`` result carries point data ``rest``: draw its points, not its pattern."""
    if path.suffix.lower() == ".obj" or not path.exists():
        return False
    import contextlib
    import io

    import meshio

    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            return "rest" in meshio.read(path).point_data
    except (Exception, SystemExit):  # noqa: BLE001 - unreadable: load_pattern names the problem
        return False


def read_sheet_mesh(path: Path, texture: Path | None = None) -> SheetPicture:
    """A still of a mesh file: a ``run`` result (point data ``rest`` and ``uv``; an OBJ
    result keeps only its UVs) or a flat pattern file."""
    import meshio

    from paperpbd.errors import PatternError
    from paperpbd.pattern import load_pattern

    path = Path(path)
    if not _has_rest_data(path):
        try:
            return picture_of_pattern(load_pattern(path, texture=texture))
        except PatternError as exc:
            if "not planar" not in str(exc):
                raise
    try:
        mesh = meshio.read(path)
    except Exception as exc:  # noqa: BLE001 - meshio raises many kinds; all mean unreadable
        raise RenderError(f"{path}: cannot read mesh ({type(exc).__name__}: {exc})") from None
    cells = [c.data for c in mesh.cells if c.type == "triangle"]
    if not cells:
        kinds = ", ".join(sorted({c.type for c in mesh.cells})) or "none"
        raise RenderError(f"{path}: no triangles to render (its cells: {kinds}); "
                          "triangulate it first")
    tri = np.concatenate(cells).astype(np.int64)
    pts = np.asarray(mesh.points, dtype=np.float64)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    pd = mesh.point_data
    uv = pd.get("uv", pd.get("obj:vt"))
    rest = pd.get("rest")
    n = len(pts)
    for name, arr, cols in (("positions", pts, 3), ("point data 'rest'", rest, 2),
                            ("texture coordinates", uv, 2)):
        if arr is None:
            continue
        arr = np.asarray(arr)
        if arr.ndim != 2 or arr.shape[0] != n or arr.shape[1] < cols:
            raise RenderError(f"{path}: its {name} have shape {arr.shape}; expected "
                              f"({n}, {cols})")
        bad = np.flatnonzero(~np.isfinite(arr[:, :cols].astype(np.float64)).all(axis=1))
        if bad.size:
            raise RenderError(f"{path}: its {name} of vertex {bad[0]} are not finite "
                              f"({bad.size} such vertices)")
    if tri.min(initial=0) < 0 or tri.max(initial=-1) >= n:
        raise RenderError(f"{path}: a triangle names a vertex outside 0..{n - 1}")
    if uv is None:
        from paperpbd.pattern.pattern import normalised_uv

        uv = normalised_uv(np.asarray(rest if rest is not None else pts[:, :2], np.float64))
    return SheetPicture(tri, np.asarray(uv, np.float64)[:, :2], pts,
                        None if rest is None else np.asarray(rest, np.float64)[:, :2],
                        texture, np.zeros(0, np.int64), str(path))


def render_still(picture: SheetPicture, view: View, path: Path | None = None,
                 fit: bool = True) -> np.ndarray:
    """Render one picture off-screen; returns (H, W, 3) uint8 and writes a PNG when ``path``.

    The camera is the view's, or (``fit``) one framing the sheet as it is now.
    """
    plotter = make_plotter(view)
    try:
        size = float(np.linalg.norm(np.ptp(picture.rest if picture.rest is not None
                                           else picture.positions, axis=0))) or 1.0
        sv = SheetView(plotter, picture.triangles, picture.uv, picture.positions,
                       picture.texture, picture.rest, view, size, picture.folds)
        sv.update(picture.positions, picture.grabbed)
        pts = picture.positions if fit else scene_points(picture.rest)
        sv.set_camera(view.camera or camera_for(pts, view, sv.strain_on))
        img = screenshot(plotter)
    finally:
        plotter.close()
    if path is not None:
        save_png(Path(path), img)
    return img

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

from paperpbd.core.geometry import edge_lengths, edge_strain, vertex_normals
from paperpbd.errors import PaperpbdError
from paperpbd.render.view import View

#: plain paper colour of the back side (RGB in [0, 1])
PAPER_COLOUR = (0.96, 0.94, 0.88)
#: front colour when a pattern has no texture image
FRONT_COLOUR = (0.99, 0.97, 0.93)
BACKGROUND = (0.80, 0.84, 0.90)
HANDLE_COLOUR = (1.0, 0.45, 0.05)
#: handle sphere radius, relative to the sheet size
HANDLE_RADIUS = 0.012
#: automatic camera: half-angle margin; the sheet's bounding sphere fills this share of the view
FILL = 0.9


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


def auto_camera(points: np.ndarray, view: View, aspect: float) -> tuple:
    """A camera (position, focal point, up) that shows the bounding sphere of ``points``.

    Args:
        points: (K, 3) float64 points to frame (the flat sheet, or a result's vertices).
        view: ``view.direction`` is the eye direction from the focal point.
        aspect: window width / height.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-9)
    d = np.asarray(view.direction, dtype=np.float64)
    d /= np.linalg.norm(d)
    half = np.radians(15.0)  # pyvista's default view angle is 30 degrees (vertical)
    if aspect < 1:  # a portrait window is limited by its width
        half = np.arctan(np.tan(half) * aspect)
    dist = radius / np.sin(half) * FILL
    up = np.array([0.0, 0.0, 1.0])
    if np.linalg.norm(np.cross(up, d)) < 1e-6:
        up = np.array([0.0, 1.0, 0.0])
    return (tuple(centre + dist * d), tuple(centre), tuple(up))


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
    """

    def __init__(self, plotter, triangles: np.ndarray, uv: np.ndarray, positions: np.ndarray,
                 texture: Path | None = None, rest: np.ndarray | None = None,
                 view: View | None = None, size: float | None = None):
        pv = _pv()
        view = view or View()
        self.plotter = plotter
        self.triangles = np.ascontiguousarray(triangles, dtype=np.int64)
        self.rest = None if rest is None else np.asarray(rest, dtype=np.float64)
        self.view = view
        positions = np.asarray(positions, dtype=np.float64)
        self.size = float(size if size is not None else
                          np.linalg.norm(np.ptp(positions, axis=0)) or 1.0)
        faces = np.hstack([np.full((len(self.triangles), 1), 3, np.int64), self.triangles])
        self.mesh = pv.PolyData(positions.copy(), faces.ravel())
        self.mesh.active_texture_coordinates = np.asarray(uv, dtype=np.float64)
        self.mesh.point_data["Normals"] = vertex_normals(self.triangles, positions)
        self.mesh.point_data.active_normals_name = "Normals"
        shading = dict(ambient=0.35, diffuse=0.65, specular=0.05)
        self.strain_on = bool(view.strain) and self.rest is not None
        if self.strain_on:
            lo, hi = np.log10(view.strain_range)
            self.mesh.cell_data["log10 strain"] = self._log_strain(positions)
            self.front = plotter.add_mesh(
                self.mesh, scalars="log10 strain", cmap="viridis", clim=(lo, hi),
                show_scalar_bar=False, **shading)
            plotter.add_scalar_bar("log10 strain", n_labels=int(hi - lo) + 1, fmt="%.0f",
                                   color="black", vertical=True, position_x=0.84,
                                   position_y=0.12, height=0.7, width=0.07,
                                   title_font_size=14, label_font_size=12)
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
        self._sphere = pv.Sphere(radius=HANDLE_RADIUS * self.size, theta_resolution=16,
                                 phi_resolution=12)
        self.handles = pv.PolyData(self._sphere.points.copy(), self._sphere.faces.copy())
        self.handle_actor = plotter.add_mesh(self.handles, color=HANDLE_COLOUR, ambient=0.3)
        self.handle_actor.SetVisibility(False)

    def _log_strain(self, positions: np.ndarray) -> np.ndarray:
        s = triangle_strain(self.rest, self.triangles, positions)
        return np.log10(np.maximum(s, 1e-300))

    def update(self, positions: np.ndarray, grabbed=()) -> None:
        """Move the sheet to ``positions`` (N, 3) and draw handles on the ``grabbed`` vertices."""
        positions = np.asarray(positions, dtype=np.float64)
        self.mesh.points[:] = positions
        self.mesh.point_data["Normals"][:] = vertex_normals(self.triangles, positions)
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
                   pattern.rest, view, pattern.size)
    pts = scene_points(pattern.rest) if camera_points is None else camera_points
    w, h = view.window_size
    sv.set_camera(view.camera or auto_camera(pts, view, w / h))
    return sv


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


class GifWriter:
    """Collects frames and writes an animated GIF (Pillow, adaptive palette) on close.

    pyvista's ``open_gif`` needs imageio, which is not a dependency; Pillow comes with
    pyvista.  Frames are quantised as they arrive so that memory stays small.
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
        self.frames.append(im.quantize(colors=128, method=Image.Quantize.MEDIANCUT))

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


class Progress:
    """A plain-text progress bar on stderr: redrawn in place on a terminal, a line every
    10% otherwise."""

    def __init__(self, total: int, label: str = "frame", stream=None, enabled: bool = True):
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.perf_counter()
        self.last_decile = -1

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        frac = min(done / self.total, 1.0)
        el = time.perf_counter() - self.t0
        fps = done / el if el > 0 else 0.0
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        line = f"{self.label} {done}/{self.total} [{bar}] {fps:.1f} frames/s"
        if self.tty:
            self.stream.write("\r" + line)
            self.stream.flush()
        elif int(frac * 10) > self.last_decile:
            self.last_decile = int(frac * 10)
            self.stream.write(line + "\n")

    def finish(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


# ---------------------------------------------------------------------------- playback


def scene_view(scene) -> View:
    """The scene's ``view`` section, or the defaults."""
    return scene.extras.get("view") or View()


def count_frames(scene) -> int:
    """How many frames playing ``scene`` produces: a drag's frames (one for a jump), one per
    solve, and ``step.frames`` for other step kinds that have it (the rest, such as grab,
    release and the shaping steps, draw no frame).  Only the progress bar uses it."""
    n = 0
    for kind, step in scene.steps:
        if kind == "drag":
            n += max(step.frames, 1)
        elif kind == "solve":
            n += 1
        else:
            n += max(int(getattr(step, "frames", 0) or 0), 0)
    return n


def fit_camera(scene, view: View) -> tuple:
    """A fixed camera that frames every frame of the scene: the scene is played once
    without pictures and the camera is fitted to the box around all its frames."""
    from paperpbd.scene import run_scene

    x0 = scene.sheet.flat_positions()
    box = [x0.min(axis=0), x0.max(axis=0)]

    def grow(sim) -> None:
        box[0] = np.minimum(box[0], sim.positions.min(axis=0))
        box[1] = np.maximum(box[1], sim.positions.max(axis=0))

    run_scene(scene, on_frame=grow)
    lo, hi = box
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    w, h = view.window_size
    return auto_camera(corners, view, w / h)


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
               view: View | None = None, plotter=None, fit: bool = False,
               on_image: Callable[[int, np.ndarray], None] | None = None) -> PlaybackStats:
    """Play a scene's steps frame by frame off-screen, as the window would, writing frames.

    Args:
        scene: a loaded ``Scene``.
        screenshots: folder for ``frame_00000.png`` ... (every ``every``-th frame, the first
            and the last always), or None.
        gif: animated GIF of the same frames, or None.
        view: overrides the scene's ``view`` section.
        plotter: an existing plotter to draw on (default: a new off-screen one).
        fit: without a camera in the view, play the scene once first and fix the camera on
            the box around all its frames (the solve is then done twice; the stats count
            the second play only).
        on_image: called with (frame number, (H, W, 3) uint8) for every rendered frame.
    Returns:
        PlaybackStats with the solve and render times measured separately.
    """
    from paperpbd.scene import run_scene

    if every < 1:
        raise RenderError(f"--every must be >= 1, got {every}")
    view = view or scene_view(scene)
    if fit and view.camera is None:
        import dataclasses

        view = dataclasses.replace(view, camera=fit_camera(scene, view))
    own = plotter is None
    plotter = plotter or make_plotter(view)
    sv = sheet_view_for(plotter, scene.pattern, scene.sheet.flat_positions(), view)
    stats = PlaybackStats()
    if screenshots is not None:
        screenshots = Path(screenshots)
        screenshots.mkdir(parents=True, exist_ok=True)
    writer = GifWriter(gif, gif_fps, gif_width) if gif is not None else None
    bar = Progress(count_frames(scene), enabled=progress)
    wants = screenshots is not None or writer is not None or on_image is not None
    if own or plotter.off_screen:
        screenshot(plotter)  # the first picture sets the pipeline up (render() is a no-op before)

    def render(positions, grabbed, frame: int, force: bool = False) -> None:
        t0 = time.perf_counter()
        sv.update(positions, grabbed)
        if wants and (force or frame % every == 0):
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

    def on_frame(sim) -> None:
        stats.frames += 1
        render(sim.positions, sim.control.grabbed, stats.frames)
        bar.update(stats.frames)

    render(scene.sheet.flat_positions(), (), 0, force=True)  # frame 0: the flat sheet
    try:
        run = run_scene(scene, on_frame=on_frame)
    finally:
        bar.finish()
    if stats.frames % every != 0 and stats.frames > 0:  # the last frame always
        render(run.sim.positions, run.sim.control.grabbed, stats.frames, force=True)
    stats.solve_time = run.sim.solve_time
    stats.metrics = run.metrics()
    if writer is not None:
        out = writer.close()
        if out is not None:
            stats.files.append(out)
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


def picture_of_pattern(pattern, positions: np.ndarray | None = None, grabbed=()) -> SheetPicture:
    """A still of a Pattern: flat (z = 0) unless ``positions`` (N, 3) are given."""
    if positions is None:
        positions = np.column_stack([pattern.rest, np.zeros(pattern.n_vertices)])
    return SheetPicture(pattern.triangles, pattern.uv, np.asarray(positions, np.float64),
                        pattern.rest, pattern.texture, np.asarray(grabbed, np.int64),
                        pattern.source)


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
    tri = np.concatenate([c.data for c in mesh.cells if c.type == "triangle"]).astype(np.int64)
    pts = np.asarray(mesh.points, dtype=np.float64)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    pd = mesh.point_data
    uv = pd.get("uv", pd.get("obj:vt"))
    rest = pd.get("rest")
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
                       picture.texture, picture.rest, view, size)
        sv.update(picture.positions, picture.grabbed)
        w, h = view.window_size
        pts = picture.positions if fit else scene_points(picture.rest)
        sv.set_camera(view.camera or auto_camera(pts, view, w / h))
        img = screenshot(plotter)
    finally:
        plotter.close()
    if path is not None:
        save_png(Path(path), img)
    return img

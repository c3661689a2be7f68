"""Benchmark problems: a sheet, its grabbed vertices, their targets per frame, a start.

Sizes are named by their vertex count (about 1k, 10k, 100k).  Every method sees the
same arrays; nothing here depends on a solver.

Cases: ``drag`` (a regular strip carried by its whole end edges), ``drag-irregular``
(the same on a jittered Delaunay strip), ``point-drag`` (the Delaunay strip held by
one vertex at each short end, one of them carried: the paper's constraint points),
``point-drag-isometric`` (the same point drag of a sheet of 80 g/m2 paper 10 cm long,
bent by the isometric energy instead of the paper's bend links), ``relax`` and
``relax-irregular`` (a square compressed by 20%, regular and Delaunay), and
``point-drag-L``, ``point-drag-star``, ``point-drag-disk`` (pieces of the shapes of
PIECES, quality-meshed by Triangle as a pattern file is, two points grabbed where the
seed says and one carried: ``piece_drag``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from paperpbd.material import PRESETS
from paperpbd.pattern.generate import rectangle
from paperpbd.pattern.pattern import Pattern
from paperpbd.pattern.triangulate import triangulate
from paperpbd.sheet import SheetModel

#: size label -> (nx, ny) cells of the 1 x 0.25 drag strip
DRAG_GRIDS = {"warmup": (16, 4), "1k": (64, 16), "10k": (200, 50), "100k": (632, 158)}
#: size label -> cells per side of the 1 x 1 relax sheet
RELAX_GRIDS = {"warmup": 8, "1k": 32, "10k": 100, "100k": 316}

#: drag: the free end's centre follows a half circle of this radius about (1 - R, 0, 0)
DRAG_RADIUS = 0.4
DRAG_FRAMES = 120
#: relax: compression of the span along x and amplitude of the starting sinusoid
RELAX_SPAN = 0.8
RELAX_AMPLITUDE = 0.01
BEND_STIFFNESS = 0.05
#: jittered Delaunay patterns: the seed (every run meshes the same sheet) and the
#: jitter of each grid point, as a fraction of the grid spacing (0.35: irregular,
#: no two points closer than 0.3 of a spacing, so no degenerate triangles)
JITTER_SEED = 20261215
JITTER = 0.35
#: point-drag-isometric: the paper preset and the strip's length in metres (1 unit)
ISOMETRIC_PAPER = "paper-80"
ISOMETRIC_STRIP_METRES = 0.1


def _star(points: int = 5, outer: float = 1.0, inner: float = 0.5) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, 2 * points, endpoint=False) + np.pi / 2
    r = np.where(np.arange(2 * points) % 2 == 0, outer, inner)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def _circle(r: float, n: int, centre=(0.0, 0.0)) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([centre[0] + r * np.cos(a), centre[1] + r * np.sin(a)])


#: point-drag-<piece>: outline and holes of each piece: a re-entrant corner, sharp
#: tips, a hole (what a net's pieces have and a strip has not)
PIECES = {
    "L": ([np.array([[0, 0], [2, 0], [2, 0.6], [0.6, 0.6], [0.6, 2], [0, 2]], float)], []),
    "star": ([_star()], []),
    "disk": ([_circle(1.0, 64)], [_circle(0.3, 32, (0.2, 0.1))]),
}
#: size label -> vertices of a piece, about (Triangle's quality mesh at the spacing
#: whose equilateral triangles would tile the piece with that many: it makes about
#: 0.8 of them)
PIECE_VERTICES = {"warmup": 300, "1k": 1000, "10k": 10000, "100k": 100000}
#: the carried grab moves this fraction of the way to the held one, rises this
#: fraction of the piece's size, and swings sideways by up to this fraction of it
PIECE_APPROACH, PIECE_RISE, PIECE_SWING = 0.35, 0.25, 0.1


@dataclass
class Problem:
    """One benchmark problem.

    sheet: the SheetModel.  start: (N, 3) float64 starting positions.
    grabbed: (G,) int64 sorted grabbed vertices.
    targets: frame f (1-based) -> (G, 3) float64 targets; for relax one frame.
    frames: number of frames.
    """

    case: str
    size: str
    sheet: SheetModel
    start: np.ndarray
    grabbed: np.ndarray
    targets: Callable[[int], np.ndarray]
    frames: int
    bend_stiffness: float = BEND_STIFFNESS
    #: weight of the isometric bending energy (constraints/isometric.py) that bends the
    #: sheet instead of the bend links (then bend_stiffness is 0); None: the bend links
    isometric: float | None = None
    #: (M,) int64 positions in ``grabbed`` of the vertices whose targets move (None: all)
    moving: np.ndarray | None = None

    @property
    def n_vertices(self) -> int:
        return self.sheet.n_vertices


def jittered_rectangle(width: float, height: float, nx: int, ny: int,
                       seed: int = JITTER_SEED, jitter: float = JITTER) -> Pattern:
    """A width x height rectangle meshed by scipy's Delaunay triangulation of an
    (nx+1) x (ny+1) grid whose points are each moved by up to ``jitter`` of a spacing
    (uniform, seeded): interior points in both directions, points of the bottom and
    top sides along x only; the left and right sides stay on the grid (so (0, h/2)
    and (width, h/2) are vertices for even ny, and a strip rolled about y has its
    ends on rulings); the outline stays the exact rectangle."""
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    hx, hy = width / nx, height / ny
    i, j = (a.ravel() for a in np.meshgrid(np.arange(nx + 1), np.arange(ny + 1)))
    dx = rng.uniform(-jitter, jitter, i.size) * hx
    dy = rng.uniform(-jitter, jitter, i.size) * hy
    side = (i == 0) | (i == nx)
    dx[side], dy[side] = 0.0, 0.0  # left and right sides stay on the grid
    dy[(j == 0) | (j == ny)] = 0.0  # bottom and top move along x only
    pts = np.column_stack([i * hx + dx, j * hy + dy])
    tri = Delaunay(pts).simplices.astype(np.int64)
    # qhull may leave slivers of collinear points along the straight sides: zero area
    p = pts[tri]
    u, v = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area2 = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    tri = tri[area2 > 1e-9 * hx * hy]
    used = np.unique(tri)
    remap = np.full(len(pts), -1, np.int64)
    remap[used] = np.arange(len(used))
    return Pattern.from_arrays(pts[used], remap[tri],
                               source=f"jittered_rectangle({width}, {height}, {nx}, {ny}, "
                               f"seed={seed})")


def _strip(size: str, irregular: bool, seed: int = JITTER_SEED) -> SheetModel:
    nx, ny = DRAG_GRIDS[size]
    return SheetModel(jittered_rectangle(1.0, 0.25, nx, ny, seed=seed) if irregular
                      else rectangle(1.0, 0.25, nx, ny))


def drag(size: str, frames: int = DRAG_FRAMES, run_frames: int | None = None,
         irregular: bool = False, points: bool = False, isometric: bool = False,
         seed: int = JITTER_SEED) -> Problem:
    """A 1 x 0.25 strip held at its x = 0 end; the x = 1 end (all its vertices, kept
    parallel to y) is carried over a half circle in the xz plane, from (1, 0) over
    (0.6, 0.4) to (0.2, 0), in ``frames`` frames, each warm-started from the last;
    ``run_frames`` runs only the first that many (same motion per frame).
    ``irregular``: the jittered Delaunay strip.  ``points``: only the vertex nearest
    the middle of each short end is grabbed (the one at x = 1 carried).  ``isometric``:
    the sheet is ISOMETRIC_PAPER, ISOMETRIC_STRIP_METRES long, bent by the isometric
    energy (its material weight) in place of the bend links.  ``seed``: the jittered
    strip's."""
    sheet = _strip(size, irregular, seed)
    r = sheet.rest
    if points:
        held = [sheet.pattern.nearest_vertex([0.0, 0.125])[0]]
        end = [sheet.pattern.nearest_vertex([1.0, 0.125])[0]]
    else:
        held = np.flatnonzero(r[:, 0] < 1e-9)
        end = np.flatnonzero(r[:, 0] > 1.0 - 1e-9)
    grabbed = np.sort(np.r_[held, end]).astype(np.int64)
    is_end = np.isin(grabbed, end)
    start = sheet.flat_positions()
    # a tiny +z bump, so that compression buckles it, the same start for every method
    # and peer (a Simulator given a flat sheet would start from the Euler arch of the
    # first frame's push instead: docs/benchmarks.md has the drags measured that way)
    start[:, 2] = 1e-4 * np.sin(np.pi * r[:, 0])
    base = start[grabbed].copy()

    def targets(f: int) -> np.ndarray:
        th = np.pi * f / frames
        t = base.copy()
        t[is_end, 0] = 1.0 - DRAG_RADIUS + DRAG_RADIUS * np.cos(th)
        t[is_end, 2] = DRAG_RADIUS * np.sin(th)
        return t

    name = "point-drag" if points else ("drag-irregular" if irregular else "drag")
    bend = {}
    if isometric:
        name += "-isometric"
        weight = PRESETS[ISOMETRIC_PAPER].isometric_stiffness(ISOMETRIC_STRIP_METRES, sheet)
        bend = {"bend_stiffness": 0.0, "isometric": weight}
    return Problem(name, size, sheet, start, grabbed, targets,
                   frames if run_frames is None else min(run_frames, frames),
                   moving=np.flatnonzero(is_end), **bend)


def piece(name: str, size: str) -> SheetModel:
    """The PIECES piece ``name`` quality-meshed by Triangle to about PIECE_VERTICES[size]
    vertices."""
    outline, holes = PIECES[name]
    return piece_from(outline, holes, PIECE_VERTICES[size], f"bench piece {name}")


def piece_from(outline: list[np.ndarray], holes: list[np.ndarray], vertices: int,
               source: str) -> SheetModel:
    """A piece with these outlines and holes quality-meshed by Triangle to about
    ``vertices`` vertices."""
    area = sum(_area(p) for p in outline) - sum(_area(h) for h in holes)
    spacing = float(np.sqrt(1.83 * area / vertices))
    return SheetModel(triangulate(outline, holes=holes, spacing=spacing, source=source))


def _area(polygon: np.ndarray) -> float:
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


def piece_drag(name: str, size: str, frames: int = DRAG_FRAMES, run_frames: int | None = None,
               seed: int = 0) -> Problem:
    """Two vertices of the piece ``name`` grabbed (drawn by ``seed``, at least 0.4 of the
    piece's size apart), the second carried in ``frames`` frames PIECE_APPROACH of the way
    to the first, up by PIECE_RISE of the size and swung sideways (across the line
    between them) by up to PIECE_SWING of it; the piece starts flat."""
    sheet = piece(name, size)
    r = sheet.rest
    rng = np.random.default_rng(seed)
    while True:
        a, b = (int(v) for v in rng.choice(sheet.n_vertices, 2, replace=False))
        if np.linalg.norm(r[a] - r[b]) >= 0.4 * sheet.size:
            break
    grabbed = np.array(sorted((a, b)), np.int64)
    start = sheet.flat_positions()
    held, carried = start[a], start[b]
    d = carried - held
    goal = held + (1.0 - PIECE_APPROACH) * d + np.array([0.0, 0.0, PIECE_RISE * sheet.size])
    across = np.array([-d[1], d[0], 0.0]) / np.linalg.norm(d[:2])
    is_end = grabbed == b

    def targets(f: int) -> np.ndarray:
        s = f / frames
        t = start[grabbed].copy()
        t[is_end] = carried + s * (goal - carried) + PIECE_SWING * sheet.size \
            * np.sin(np.pi * s) * across
        return t

    return Problem(f"point-drag-{name}", size, sheet, start, grabbed, targets,
                   frames if run_frames is None else min(run_frames, frames),
                   moving=np.flatnonzero(is_end))


def relax(size: str, irregular: bool = False) -> Problem:
    """A 1 x 1 sheet compressed to 80% along x, both x-edges pinned, from a small
    sinusoid z = 0.01 sin(pi x): it must buckle into an arch of arc length 1.
    ``irregular``: the jittered Delaunay square."""
    n = RELAX_GRIDS[size]
    sheet = SheetModel(jittered_rectangle(1.0, 1.0, n, n) if irregular
                       else rectangle(1.0, 1.0, n, n))
    r = sheet.rest
    start = np.column_stack([RELAX_SPAN * r[:, 0], r[:, 1],
                             RELAX_AMPLITUDE * np.sin(np.pi * r[:, 0])])
    grabbed = np.flatnonzero((r[:, 0] < 1e-9) | (r[:, 0] > 1.0 - 1e-9))
    fixed = start[grabbed].copy()
    return Problem("relax-irregular" if irregular else "relax", size, sheet, start, grabbed,
                   lambda f: fixed, 1)


#: case name -> problem builder (size, frames, run_frames) for the drags, (size) for relax
DRAG_CASES: dict[str, Callable[..., Problem]] = {
    "drag": drag,
    "drag-irregular": lambda size, *a: drag(size, *a, irregular=True),
    "point-drag": lambda size, *a: drag(size, *a, irregular=True, points=True),
    "point-drag-isometric": lambda size, *a: drag(size, *a, irregular=True, points=True,
                                                  isometric=True),
}
RELAX_CASES: dict[str, Callable[[str], Problem]] = {
    "relax": relax,
    "relax-irregular": lambda size: relax(size, irregular=True),
}

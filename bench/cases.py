"""Benchmark problems: a sheet, its grabbed vertices, their targets per frame, a start.

Sizes are named by their vertex count (about 1k, 10k, 100k).  Every method sees the
same arrays; nothing here depends on a solver.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from paperpbd.pattern.generate import rectangle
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

    @property
    def n_vertices(self) -> int:
        return self.sheet.n_vertices


def drag(size: str, frames: int = DRAG_FRAMES, run_frames: int | None = None) -> Problem:
    """A 1 x 0.25 strip held at its x = 0 end; the x = 1 end (all its vertices, kept
    parallel to y) is carried over a half circle in the xz plane, from (1, 0) over
    (0.6, 0.4) to (0.2, 0), in ``frames`` frames, each warm-started from the last;
    ``run_frames`` runs only the first that many (same motion per frame)."""
    nx, ny = DRAG_GRIDS[size]
    sheet = SheetModel(rectangle(1.0, 0.25, nx, ny))
    r = sheet.rest
    held = np.flatnonzero(r[:, 0] < 1e-9)
    end = np.flatnonzero(r[:, 0] > 1.0 - 1e-9)
    grabbed = np.sort(np.r_[held, end])
    is_end = np.isin(grabbed, end)
    start = sheet.flat_positions()
    # the same tiny +z bump the Simulator gives a flat sheet, so compression buckles it
    start[:, 2] = 1e-4 * np.sin(np.pi * r[:, 0])
    base = start[grabbed].copy()

    def targets(f: int) -> np.ndarray:
        th = np.pi * f / frames
        t = base.copy()
        t[is_end, 0] = 1.0 - DRAG_RADIUS + DRAG_RADIUS * np.cos(th)
        t[is_end, 2] = DRAG_RADIUS * np.sin(th)
        return t

    return Problem("drag", size, sheet, start, grabbed, targets,
                   frames if run_frames is None else min(run_frames, frames))


def relax(size: str) -> Problem:
    """A 1 x 1 sheet compressed to 80% along x, both x-edges pinned, from a small
    sinusoid z = 0.01 sin(pi x): it must buckle into an arch of arc length 1."""
    n = RELAX_GRIDS[size]
    sheet = SheetModel(rectangle(1.0, 1.0, n, n))
    r = sheet.rest
    start = np.column_stack([RELAX_SPAN * r[:, 0], r[:, 1],
                             RELAX_AMPLITUDE * np.sin(np.pi * r[:, 0])])
    grabbed = np.flatnonzero((r[:, 0] < 1e-9) | (r[:, 0] > 1.0 - 1e-9))
    fixed = start[grabbed].copy()
    return Problem("relax", size, sheet, start, grabbed, lambda f: fixed, 1)


CASES = {"drag": drag, "relax": relax}


def shape_available() -> bool:
    """The shape case needs the shaping issue's cylinder and cone operations."""
    from paperpbd.simulator import Simulator

    return hasattr(Simulator, "cylinder") and hasattr(Simulator, "cone")

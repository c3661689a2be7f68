"""Simulator: a sheet, its state and a solver, driven by grabs and drags."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from paperpbd.errors import SolverError
from paperpbd.sheet import SheetModel
from paperpbd.solvers import kernels, make_solver
from paperpbd.state import State

#: relative height of the bump a perfectly flat sheet gets before its first solve, so
#: that compression buckles it; the bump is towards +z, the printed side
FLAT_BUCKLE_BUMP = 1e-4


class Simulator:
    """Advance a sheet under grabbed-vertex targets.

    Args:
        sheet: the static sheet model.
        method: solver name (``gs`` or ``newton``).
        bend_stiffness: weight k of the bend links (energy 0.5 k C^2; stretch is hard).
        iterations: per-frame iteration budget of ``step``.
        tolerance: a frame stops early once max edge strain is below this (0: never).
    """

    def __init__(self, sheet: SheetModel, method: str = "gs", bend_stiffness: float = 0.05,
                 iterations: int = 30, tolerance: float = 1e-4, positions=None):
        self.sheet = sheet
        self.solver = make_solver(method, sheet, bend_stiffness)
        self.iterations = int(iterations)
        self.tolerance = float(tolerance)
        x = sheet.flat_positions() if positions is None else np.array(positions, np.float64)
        self.state = State(np.ascontiguousarray(x))
        self.total_iterations = 0
        self.frames = 0
        self.solve_time = 0.0

    @property
    def positions(self) -> np.ndarray:
        return self.state.positions

    @property
    def method(self) -> str:
        return self.solver.name

    def grab(self, vertices, targets=None) -> None:
        """Hold vertices (at their current positions, or at ``targets``)."""
        self.state.grab(vertices, targets)
        self.solver.set_grabbed(self.state.grabbed)

    def release(self, vertices=None) -> None:
        """Let go of some grabbed vertices (all when None)."""
        self.state.release(vertices)
        self.solver.set_grabbed(self.state.grabbed)

    def set_target(self, vertex: int, target) -> None:
        self.state.set_target(vertex, target)

    def step(self, iterations: int | None = None) -> int:
        """One frame: grabbed vertices jump to their targets, the solver relaxes the rest."""
        budget = self.iterations if iterations is None else int(iterations)
        return self._relax(budget, self.tolerance)

    def solve(self, tolerance: float = 1e-6, max_iterations: int = 10_000) -> int:
        """Iterate until max edge strain < tolerance (or max_iterations); returns iterations."""
        return self._relax(int(max_iterations), float(tolerance))

    def drag(self, vertex: int, to, frames: int, iterations: int | None = None,
             on_frame: Callable[[int], None] | None = None) -> None:
        """Move a grabbed vertex's target in a straight line to ``to`` over ``frames`` frames."""
        start = self.state.target_of(vertex).copy()
        to = np.asarray(to, dtype=np.float64)
        for f in range(1, int(frames) + 1):
            self.set_target(vertex, start + (to - start) * (f / frames))
            self.step(iterations)
            if on_frame is not None:
                on_frame(f)

    def _relax(self, budget: int, tolerance: float) -> int:
        t0 = time.perf_counter()
        x = self.state.positions
        before = x.copy()
        x[self.state.grabbed] = self.state.targets
        self._buckle_if_flat(x)
        self.solver.begin_frame()
        done = self.solver.iterate(x, budget, tolerance)
        if not np.isfinite(x).all():
            x[:] = before
            raise SolverError(f"solver '{self.method}' produced non-finite positions; "
                              "the previous frame was kept")
        self.total_iterations += done
        self.frames += 1
        self.solve_time += time.perf_counter() - t0
        return done

    def _buckle_if_flat(self, x: np.ndarray) -> None:
        z = x[:, 2]
        free = self.solver.inv_mass > 0
        if not free.any() or np.ptp(z) > 1e-12 * self.sheet.size:
            return
        r = self.sheet.rest
        lo, span = r.min(0), np.maximum(np.ptp(r, axis=0), 1e-300)
        u = (r - lo) / span
        bump = np.sin(np.pi * u[:, 0]) * np.sin(np.pi * u[:, 1])
        x[free, 2] += FLAT_BUCKLE_BUMP * self.sheet.size * bump[free]

    def max_strain(self) -> float:
        return float(kernels.max_strain(self.state.positions, self.sheet.edges,
                                        self.sheet.edge_rest_length))

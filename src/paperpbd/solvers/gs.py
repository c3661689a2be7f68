"""Position-based Gauss-Seidel (XPBD) over stretch and bend links, colour-parallel."""

from __future__ import annotations

import numpy as np

from paperpbd.sheet import SheetModel
from paperpbd.solvers import kernels
from paperpbd.solvers.base import Solver


class GaussSeidelSolver(Solver):
    """XPBD sweeps: stretch links hard, bend links unilateral with compliance 1/k.

    The multipliers accumulate over the iterations of a frame (so the bend
    stiffness does not depend on the iteration count) and restart at each frame.
    """

    name = "gs"
    CHECK_EVERY = 10

    def __init__(self, sheet: SheetModel, bend_stiffness: float = 0.05):
        super().__init__(sheet, bend_stiffness)
        self.lam = np.zeros(sheet.links.shape[0])
        k = self.bend_stiffness
        self.bend_compliance = np.inf if k <= 0 else 1.0 / k
        self._links = sheet.links
        self._rest = sheet.link_rest_length
        self._is_bend = sheet.link_is_bend
        if k <= 0:  # bend off: drop the bend links instead of projecting them with alpha = inf
            e = sheet.n_edges
            from paperpbd.sheet import colour_links

            self._links = np.ascontiguousarray(sheet.links[:e])
            self._rest = np.ascontiguousarray(sheet.link_rest_length[:e])
            self._is_bend = np.ascontiguousarray(sheet.link_is_bend[:e])
            self._ptr, self._order = colour_links(self._links, sheet.n_vertices)
            self.bend_compliance = 0.0
        else:
            self._ptr, self._order = sheet.link_colour_ptr, sheet.link_order

    def begin_frame(self) -> None:
        self.lam[:] = 0.0

    def iterate(self, x: np.ndarray, iterations: int, tolerance: float = 0.0) -> int:
        """Sweep up to ``iterations`` times; with a tolerance, stop once max strain is below it
        (checked every CHECK_EVERY sweeps, which costs about one sweep each time)."""
        done, iterations = 0, int(iterations)
        edges, erest = self.sheet.edges, self.sheet.edge_rest_length
        while done < iterations:
            if tolerance > 0 and kernels.max_strain(x, edges, erest) < tolerance:
                break
            chunk = min(self.CHECK_EVERY if tolerance > 0 else iterations, iterations - done)
            kernels.project_links_coloured(x, self.inv_mass, self._links, self._rest,
                                           self._is_bend, self.bend_compliance, self._ptr,
                                           self._order, chunk, self.lam)
            done += chunk
        return done

"""Position-based Gauss-Seidel (XPBD) over every constraint kind, colour-parallel links."""

from __future__ import annotations

import numpy as np

from paperpbd.model import Links, Model
from paperpbd.solvers.base import Solver, residual, row_target, row_weights
from paperpbd.state import Control, State


class GaussSeidelSolver(Solver):
    """XPBD sweeps: stretch links and hard rows exact, bend links unilateral with
    compliance 1/k, soft rows with compliance 1/w.

    The multipliers accumulate over the iterations of a frame (so stiffness does not
    depend on the iteration count) and restart at each frame.
    """

    name = "gs"
    #: with a tolerance, max strain is checked every this many sweeps (it costs a sweep)
    CHECK_EVERY = 10

    def __init__(self, model: Model):
        super().__init__(model)
        self.links = model.links  # stretch links alone when bending is off
        self.link_weight = np.where(self.links.is_bend, self.bend_stiffness, np.inf)
        self.lam = np.zeros(len(self.links))
        self.row_lam = [np.zeros((len(r), r.n_rows)) for r in model.rows]

    def begin_frame(self) -> None:
        self.lam[:] = 0.0
        for lam in self.row_lam:
            lam[:] = 0.0

    def step(self, state: State, control: Control, iterations: int,
             tolerance: float = 0.0) -> int:
        self.refresh(control)
        x = state.positions
        rows = [(r, lam, row_weights(r, control, np.inf), row_target(r, control))
                for r, lam in zip(self.model.rows, self.row_lam, strict=True)]
        done, iterations = 0, int(iterations)
        while done < iterations:
            if tolerance > 0 and residual(self, x, control) < tolerance:
                break
            chunk = min(self.CHECK_EVERY if tolerance > 0 else iterations, iterations - done)
            if not rows:
                self.links.project(x, self.inv_mass, self.lam, self.link_weight, chunk)
            else:  # interleave the kinds sweep by sweep
                for _ in range(chunk):
                    self.links.project(x, self.inv_mass, self.lam, self.link_weight, 1)
                    for r, lam, w, t in rows:
                        r.project(x, self.inv_mass, lam, w, 1, t)
            done += chunk
        return done


__all__ = ["GaussSeidelSolver", "Links"]

"""Projective dynamics with a prefactored Laplacian, then Gauss-Newton.

A frame starts with projective-dynamics (local-global) steps: every link is
projected on its constraint set (local step, numba) and the positions that fit
the projections best in least squares are found with one back-substitution of
the weighted graph Laplacian of the links (global step).  The Laplacian depends
only on the grab set, so it is factored once in ``set_grabbed`` (60 ms at 10k
vertices in SuperLU) and a step costs ~3 ms at 10k.  These steps move the whole
sheet at once -- the global error local sweeps cannot remove -- but converge
only linearly and stall near strain 1e-2..1e-3, so once the strain is below
``SWITCH_STRAIN`` or stops falling the frame continues with the ``newton``
solver's Gauss-Newton iterations (same energy, same safeguard), which converge
fast from there.  The fixed point is therefore newton's: the PD phase only
supplies the starting point.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from paperpbd.sheet import SheetModel
from paperpbd.solvers import kernels
from paperpbd.solvers.newton import GaussNewtonSolver


class HybridSolver(GaussNewtonSolver):
    """PD steps on a prefactored Laplacian, then Gauss-Newton (the ``newton`` solver).

    Attributes:
        pd_bend_weight: weight of bend links relative to stretch links in the PD phase.
        switch_strain: the frame goes over to Gauss-Newton below this max strain.
        stall_ratio: ... or when PD_CHECK steps reduce max strain by less than this factor.
        pd_steps, gn_steps: counts of each kind of step run (for the benchmark).
    """

    name = "hybrid"
    SWITCH_STRAIN = 5e-3
    STALL_RATIO = 0.9
    PD_CHECK = 20
    #: at most this many PD steps per frame before Gauss-Newton takes over
    PD_MAX = 60

    def __init__(self, sheet: SheetModel, bend_stiffness: float = 0.05):
        self.pd_bend_weight = 0.05
        self.switch_strain = self.SWITCH_STRAIN
        self.stall_ratio = self.STALL_RATIO
        self.pd_steps = 0
        self.gn_steps = 0
        super().__init__(sheet, bend_stiffness)

    def set_grabbed(self, grabbed: np.ndarray) -> None:
        super().set_grabbed(grabbed)
        n = self.sheet.n_vertices
        free = self.dof >= 0
        self._free = free
        self._row = -np.ones(n, np.int64)
        self._row[free] = np.arange(int(free.sum()))
        w = np.where(self._is_bend, self.pd_bend_weight, 1.0)
        self._pd_weight = np.ascontiguousarray(w)
        i, j = self._links[:, 0], self._links[:, 1]
        lap = sp.coo_matrix((np.r_[w, w, -w, -w], (np.r_[i, j, i, j], np.r_[i, j, j, i])),
                            shape=(n, n)).tocsr()
        self._lap_fixed = lap[free][:, ~free].tocsr()
        self._fixed = np.flatnonzero(~free)
        self._rhs = np.zeros((int(free.sum()), 3))
        self._lu = None
        if free.any():
            self._lu = splu(lap[free][:, free].tocsc(), permc_spec="MMD_AT_PLUS_A",
                            diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        self.begin_frame()

    def begin_frame(self) -> None:
        self._phase_pd = True
        self._pd_count = 0  # PD steps run in this frame
        self._pd_last = np.inf  # max strain at the last stall check

    def pd_step(self, x: np.ndarray) -> None:
        """One local-global step on x (N, 3), in place."""
        self._rhs[:] = 0.0
        kernels.accumulate_projections(x, self._links, self._rest, self._is_bend,
                                       self._pd_weight, self._row, self._rhs)
        if self._fixed.size:
            self._rhs -= self._lap_fixed @ x[self._fixed]
        x[self._free] = self._lu.solve(self._rhs)
        self.pd_steps += 1

    def iterate(self, x: np.ndarray, iterations: int, tolerance: float = 0.0) -> int:
        if self.n_dof == 0:
            return 0
        edges, erest = self.sheet.edges, self.sheet.edge_rest_length
        done, budget = 0, int(iterations)
        strain = kernels.max_strain(x, edges, erest)
        start, start_strain = (x.copy(), strain) if self._phase_pd else (None, 0.0)
        while self._phase_pd and done < budget:
            if tolerance > 0 and strain < tolerance:
                return done
            if strain < self.switch_strain:
                self._phase_pd = False
                break
            before = x.copy()
            self.pd_step(x)
            done += 1
            self._pd_count += 1
            previous, strain = strain, kernels.max_strain(x, edges, erest)
            if not strain <= max(previous, self._pd_last) * 10.0:  # diverging or NaN: undo
                x[:] = before
                self._phase_pd = False
                break
            if self._pd_count >= self.PD_MAX:
                self._phase_pd = False
                break
            if self._pd_count % self.PD_CHECK == 0:
                if strain > self.stall_ratio * self._pd_last:
                    self._phase_pd = False
                    break
                self._pd_last = strain
        if start is not None and not self._phase_pd and not strain < start_strain:
            x[:] = start  # PD made it worse (e.g. a small correction after a small move)
        if done < budget:
            n = super().iterate(x, budget - done, tolerance)
            self.gn_steps += n
            done += n
        return done

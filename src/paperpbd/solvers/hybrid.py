"""Anderson-accelerated projective dynamics on a prefactored Laplacian, then Gauss-Newton.

A frame starts with projective-dynamics (local-global) steps: every link is
projected on its constraint set (local step, numba) and the positions that fit
the projections best in least squares come from one back-substitution with the
weighted graph Laplacian of the links (global step).  The Laplacian depends only
on the grab set, so it is factored once in ``set_grabbed`` (60 ms at 10k vertices
in SuperLU) and a step costs a few ms at 10k.  These steps move the whole sheet
at once -- the global error local sweeps cannot remove -- and follow large
rotations exactly, but converge only linearly; Anderson acceleration (Peng et al.
2018, "Anderson acceleration for geometry optimization and physics simulation")
mixes the last ``anderson_depth`` steps and is kept only when it lowers the PD
energy, else the plain step is taken (so the PD energy never rises).

The PD energy weights bend links by ``pd_bend_weight`` against stretch links, so
its minimum is not quite newton's; once the strain is below ``switch_strain`` or
PD stops making progress, the frame continues with the ``newton`` solver's
Gauss-Newton iterations (same energy and safeguard as ``newton``), which converge
fast from a nearly isometric start.  The PD phase only supplies the start.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from paperpbd.sheet import SheetModel
from paperpbd.solvers import kernels
from paperpbd.solvers.newton import GaussNewtonSolver


class HybridSolver(GaussNewtonSolver):
    """Anderson-accelerated PD steps on a prefactored Laplacian, then Gauss-Newton.

    Attributes:
        pd_bend_weight: weight of bend links relative to stretch links in the PD phase.
        anderson_depth: how many past steps Anderson acceleration mixes (0: plain PD).
        switch_strain: the frame goes over to Gauss-Newton below this max strain.
        stall_ratio: ... or when PD_CHECK PD steps reduce max strain by less than this.
        pd_steps, gn_steps: counts of each kind of step run (for the benchmark).
    """

    name = "hybrid"
    SWITCH_STRAIN = 1e-4
    STALL_RATIO = 0.97
    PD_CHECK = 20
    #: at most this many PD steps per frame before Gauss-Newton takes over
    PD_MAX = 400
    #: on sheets of at most GN_FIRST_MAX_VERTICES vertices (where a Gauss-Newton step
    #: costs a few ms), a frame whose mean edge strain starts below GN_FIRST_MEAN_STRAIN
    #: skips the PD phase: a small local error (a grabbed vertex moved a little) is
    #: then removed in a few Gauss-Newton steps, as newton does, while PD would spend
    #: the frame's budget before handing over (measured on assets/scenes/strip_drag.json)
    GN_FIRST_MAX_VERTICES = 1000
    GN_FIRST_MEAN_STRAIN = 1e-2

    def __init__(self, sheet: SheetModel, bend_stiffness: float = 0.05):
        self.pd_bend_weight = 1e-3
        self.anderson_depth = 5
        self.switch_strain = self.SWITCH_STRAIN
        self.stall_ratio = self.STALL_RATIO
        self.extrapolate = True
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
        self._prev_end = None  # free positions at the end of the previous frame
        self._tracking = False  # the last frame ended converged: start with Gauss-Newton
        if free.any():
            self._lu = splu(lap[free][:, free].tocsc(), permc_spec="MMD_AT_PLUS_A",
                            diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        self.begin_frame()

    def begin_frame(self) -> None:
        # PD first, unless the last frame converged (small moves then take Gauss-Newton
        # a few steps, as in newton; PD would spend the budget before handing over)
        self._phase_pd = not getattr(self, "_tracking", False)
        self._pd_count = 0  # PD steps run in this frame
        self._pd_last = np.inf  # lowest max strain up to the last stall check
        self._pd_best = np.inf  # lowest max strain of the PD steps so far
        self._history: list[tuple[np.ndarray, np.ndarray]] = []  # Anderson: (G(x), G(x) - x)
        self._local = None  # (energy, rhs) of the current iterate, when known
        self._frame_start = True

    # ------------------------------------------------------------------ PD phase

    def _local_step(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """PD energy of x and the right-hand side of its global step, (F, 3)."""
        rhs = np.zeros_like(self._rhs)
        energy = kernels.accumulate_projections(x, self._links, self._rest, self._is_bend,
                                                self._pd_weight, self._row, rhs)
        if self._fixed.size:
            rhs -= self._lap_fixed @ x[self._fixed]
        return float(energy), rhs

    def pd_step(self, x: np.ndarray) -> None:
        """One plain local-global step on x (N, 3), in place."""
        _, rhs = self._local_step(x)
        x[self._free] = self._lu.solve(rhs)
        self.pd_steps += 1

    def _anderson_step(self, x: np.ndarray) -> None:
        """One Anderson-accelerated PD step on x, in place; the PD energy does not rise."""
        free = self._free
        if self._local is None:
            self._local = self._local_step(x)
        e_x, rhs = self._local
        g = self._lu.solve(rhs)  # plain step G(x), free rows only
        f = g - x[free]
        hist = self._history
        hist.append((g.ravel(), f.ravel()))
        if len(hist) > self.anderson_depth + 1:
            hist.pop(0)
        self.pd_steps += 1
        if len(hist) > 1:
            dg = np.stack([hist[a + 1][0] - hist[a][0] for a in range(len(hist) - 1)], 1)
            df = np.stack([hist[a + 1][1] - hist[a][1] for a in range(len(hist) - 1)], 1)
            gamma = np.linalg.lstsq(df, f.ravel(), rcond=None)[0]
            cand = x.copy()
            cand[free] = (g.ravel() - dg @ gamma).reshape(-1, 3)
            local = self._local_step(cand)
            if np.isfinite(local[0]) and local[0] < e_x:
                x[:] = cand
                self._local = local
                return
            self._history = [hist[-1]]  # rejected: restart the history from the plain step
        x[free] = g
        self._local = self._local_step(x)

    def _mean_strain(self, x: np.ndarray) -> float:
        e = self.sheet.edges
        length = np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1)
        return float(np.mean(np.abs(length - self.sheet.edge_rest_length)
                             / self.sheet.edge_rest_length))

    def _warm_start(self, x: np.ndarray, strain: float) -> float:
        """Move free vertices on by their motion over the last frame (smooth drags),
        kept only where it lowers the max strain; returns the max strain of x."""
        free = self._free
        end = x[free]
        if self.extrapolate and self._prev_end is not None:
            moved = x.copy()
            moved[free] = 2.0 * end - self._prev_end
            s = kernels.max_strain(moved, self.sheet.edges, self.sheet.edge_rest_length)
            if s < strain:
                x[:] = moved
                strain = s
        self._prev_end = end
        return strain

    def iterate(self, x: np.ndarray, iterations: int, tolerance: float = 0.0) -> int:
        if self.n_dof == 0:
            return 0
        edges, erest = self.sheet.edges, self.sheet.edge_rest_length
        done, budget = 0, int(iterations)
        strain = kernels.max_strain(x, edges, erest)
        if self._frame_start:
            self._frame_start = False
            strain = self._warm_start(x, strain)
            if (self._phase_pd and self.sheet.n_vertices <= self.GN_FIRST_MAX_VERTICES
                    and self._mean_strain(x) < self.GN_FIRST_MEAN_STRAIN):
                self._phase_pd = False  # a small, local error on a small sheet: GN first
        if self._phase_pd:
            start, start_strain = x.copy(), strain
            self._local = None  # x may have been moved since the last call (targets)
        while self._phase_pd and done < budget:
            if tolerance > 0 and strain < tolerance:
                return done
            if strain < self.switch_strain:
                self._phase_pd = False
                break
            self._anderson_step(x)
            done += 1
            self._pd_count += 1
            strain = kernels.max_strain(x, edges, erest)
            self._pd_best = min(self._pd_best, strain)
            if not np.isfinite(strain) or self._pd_count >= self.PD_MAX:
                self._phase_pd = False
            elif self._pd_count % self.PD_CHECK == 0:
                # max strain oscillates under Anderson mixing: judge progress by the best
                if self._pd_best > self.stall_ratio * self._pd_last:
                    self._phase_pd = False
                self._pd_last = self._pd_best
            if not self._phase_pd and not strain < start_strain:
                x[:] = start  # PD made it worse: hand Gauss-Newton the frame's start
        if done < budget:
            n = super().iterate(x, budget - done, tolerance)
            self.gn_steps += n
            done += n
        strain = kernels.max_strain(x, edges, erest)
        self._tracking = bool(strain < max(tolerance, self.switch_strain))
        return done

"""Anderson-accelerated projective dynamics on a prefactored Laplacian, then Gauss-Newton.

A frame starts with projective-dynamics (local-global) steps: every link is
projected on its constraint set (local step, numba) and the positions that fit
the projections best in least squares come from one back-substitution with the
graph Laplacian of the stretch links (global step; the soft bend links enter its
right-hand side).  The Laplacian depends only on the grab set, so it is factored
once in ``set_grabbed`` (16 ms at 10k vertices in SuperLU) and a step costs about
2 ms at 10k.  These steps move the whole sheet
at once -- the global error local sweeps cannot remove -- and follow large
rotations exactly, but converge only linearly; Anderson acceleration (Peng et al.
2018, "Anderson acceleration for geometry optimization and physics simulation")
mixes the last ``anderson_depth`` steps and is kept only when it lowers the PD
energy, else the plain step is taken (so the PD energy never rises).

The PD energy weights bend links by ``pd_bend_weight`` against stretch links, so
its minimum is not quite newton's; once the strain is below ``switch_strain`` or
PD stops making progress, the frame continues with the ``newton`` solver's
Gauss-Newton iterations (same energy and safeguard as ``newton``), which converge
fast from a nearly isometric start -- on sheets of at most GN_MAX_VERTICES
vertices; larger sheets stay with PD, where a factorisation costs too much.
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
        pd_boundary_weight: weight of boundary stretch links in the PD phase.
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
    #: on sheets where Gauss-Newton runs, a frame whose mean edge strain starts below
    #: GN_FIRST_MEAN_STRAIN skips the PD phase: a small local error (a grabbed vertex
    #: moved a little) is removed in a few Gauss-Newton steps, while PD would spend the
    #: frame's budget before handing over (assets/scenes/strip_drag.json, 451 vertices:
    #: worst frame 9.2e-5 against 1.5e-1 with PD first)
    GN_FIRST_MEAN_STRAIN = 1e-2
    #: Gauss-Newton runs only on sheets of at most this many vertices.  Above, one
    #: factorisation costs more than a hundred PD steps (0.3 s at 10k vertices against
    #: 2-3 ms) and from PD's hand-over point it did not lower the strain (relax case at
    #: 10k: 2.0e-3 before, 2.2e-3 after five Gauss-Newton steps and 4 s).  At 1105
    #: vertices (the benchmark's 1k drag) a step costs 17 ms against 0.2 ms for PD,
    #: and PD with predict() keeps every frame at 30 steps under 1.5e-3 (median 2e-5).
    GN_MAX_VERTICES = 1000
    #: PD weight of boundary edges against interior ones.  A boundary edge has one
    #: triangle to hold it, and the PD steps leave it the most stretched (the max
    #: strain sat on the strip's long edges); weight 3 evens that out (measured, 10k
    #: vertices: drag at 10 steps a frame, median frame strain 2.0e-3 -> 1.25e-3;
    #: relax to 1e-4 in 0.72 s instead of 1.31 s; weight 10 helped the drag more and
    #: slowed the relax)
    PD_BOUNDARY_WEIGHT = 3.0
    #: predict() extrapolates only frames in which no link turned more than this (rad)
    PREDICT_MAX_TURN = 0.5
    #: ... and whose grabbed move is within 60 degrees of the last frame's
    PREDICT_MIN_COSINE = 0.5
    #: weight of the proximal term of the global step, relative to the mean degree
    PROXIMAL = 1e-8

    def __init__(self, sheet: SheetModel, bend_stiffness: float = 0.05):
        self.pd_bend_weight = 1e-3
        self.pd_boundary_weight = self.PD_BOUNDARY_WEIGHT
        self.anderson_depth = 5
        self.switch_strain = self.SWITCH_STRAIN
        self.stall_ratio = self.STALL_RATIO
        self.pd_steps = 0
        self.gn_steps = 0
        super().__init__(sheet, bend_stiffness)

    def set_grabbed(self, grabbed: np.ndarray) -> None:
        super().set_grabbed(grabbed)
        n = self.sheet.n_vertices
        free = self.dof >= 0
        self._free_index = np.flatnonzero(free)
        self._grabbed = np.asarray(grabbed, dtype=np.int64)
        self._prev_end = self._end = None  # frame ends, for predict()
        # whether Gauss-Newton ran in the frame before the last and in the last (None:
        # no frame solved since the grab)
        self._last_kind = None
        self._frame_used_gn = None
        self._row = -np.ones(n, np.int64)
        self._row[free] = np.arange(int(free.sum()))
        w = np.where(self._is_bend, self.pd_bend_weight, 1.0)
        w[: self.sheet.n_edges][self._boundary_edge_mask()] = self.pd_boundary_weight
        self._pd_weight = np.ascontiguousarray(w)
        # the global matrix M is the Laplacian of the stretch links alone; the bend links'
        # part L_b of the PD Laplacian L = M + L_b moves to the right-hand side (the local
        # step adds w (p_k - d_k) for them), so a step is x <- x - M^-1 grad E_PD, which
        # lowers E_PD while M >= L / 2 (w_bend = 1e-3 << 1) and costs half of a solve
        # with L (0.85 against 1.8 ms at 10k vertices)
        e = self.sheet.edges
        i, j = e[:, 0], e[:, 1]
        one = w[: len(e)]
        lap = sp.coo_matrix((np.r_[one, one, -one, -one],
                             (np.r_[i, j, i, j], np.r_[i, j, j, i])), shape=(n, n)).tocsr()
        self._lap_fixed = lap[free][:, ~free].tocsr()
        self._fixed = np.flatnonzero(~free)
        self._rhs = np.zeros((int(free.sum()), 3))
        self._lu = None
        self._prox = 0.0
        if free.any():
            # a piece with no grabbed vertex leaves the Laplacian singular (it may
            # translate freely): a proximal term eps |x - x_k|^2 pins that mode to the
            # current position without moving the fixed points of the step
            a = lap[free][:, free].tocsc()
            self._prox = self.PROXIMAL * float(a.diagonal().mean())
            a = (a + self._prox * sp.identity(a.shape[0], format="csc")).tocsc()
            self._lu = splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                            options={"SymmetricMode": True})
        self.begin_frame()

    def begin_frame(self) -> None:
        self._phase_pd = True
        self._pd_count = 0  # PD steps run in this frame
        self._pd_last = np.inf  # lowest max strain up to the last stall check
        self._pd_best = np.inf  # lowest max strain of the PD steps so far
        self._reset_anderson()
        self._local = None  # (energy, rhs, max strain) of the current iterate, when known
        self._frame_start = True

    def _boundary_edge_mask(self) -> np.ndarray:
        """(E,) bool: the mesh edges on the sheet's boundary (one triangle only)."""
        n = self.sheet.n_vertices
        b = np.sort(self.sheet.boundary_edges, axis=1)
        e = np.sort(self.sheet.edges, axis=1)
        return np.isin(e[:, 0] * n + e[:, 1], b[:, 0] * n + b[:, 1])

    def _gn_allowed(self) -> bool:
        return self.sheet.n_vertices <= self.GN_MAX_VERTICES

    # ------------------------------------------------------------------ PD phase

    def _reset_anderson(self) -> None:
        """Empty history; the work arrays are (re)made when the depth or size changed."""
        n, m = 3 * self.sheet.n_vertices, max(int(self.anderson_depth), 0)
        if getattr(self, "_d_g", None) is None or self._d_g.shape != (m, n):
            self._d_g, self._d_f = np.zeros((m, n)), np.zeros((m, n))
            self._gram = np.zeros((m, m))
            self._last = np.zeros((2, n))
            self._g = np.zeros((self.sheet.n_vertices, 3))
            self._cand = np.zeros((self.sheet.n_vertices, 3))
        self._anderson_state = np.zeros(3, np.int64)  # count, head, have_last

    def _local_step(self, x: np.ndarray) -> tuple[float, np.ndarray, float]:
        """PD energy of x, the right-hand side of its global step (F, 3), and the max
        edge strain of x."""
        rhs = np.zeros_like(self._rhs)
        energy, strain = kernels.accumulate_projections(x, self._links, self._rest,
                                                        self._is_bend, self._pd_weight,
                                                        self._row, rhs)
        if self._fixed.size:
            rhs -= self._lap_fixed @ x[self._fixed]
        rhs += self._prox * x[self._free_index]
        return float(energy), rhs, float(strain)

    def pd_step(self, x: np.ndarray) -> None:
        """One plain local-global step on x (N, 3), in place."""
        rhs = self._local_step(x)[1]
        x[self._free_index] = self._lu.solve(rhs)
        self.pd_steps += 1

    def _anderson_step(self, x: np.ndarray) -> None:
        """One Anderson-accelerated PD step on x, in place; the PD energy does not rise.

        The mixing runs in numba on flattened (N, 3) arrays (grabbed rows are fixed
        points of G, so they mix to themselves); at 10k vertices numpy's temporaries
        cost as much as the back-substitution."""
        if self._local is None:
            self._local = self._local_step(x)
        e_x, rhs, _ = self._local
        g, cand = self._g, self._cand
        kernels.scatter_free_rows(x, self._lu.solve(rhs), self._free_index, g)
        self.pd_steps += 1
        if kernels.anderson_mix(x.reshape(-1), g.reshape(-1), self._last, self._d_g,
                                self._d_f, self._gram, self._anderson_state,
                                cand.reshape(-1)):
            local = self._local_step(cand)
            if np.isfinite(local[0]) and local[0] < e_x:
                x[:] = cand
                self._local = local
                return
            # rejected: restart the history from the plain step.  Keeping it lets the
            # relax case at 10k reach 1e-5 in 3.9 s instead of 9.5 s, but slowed the
            # 100k relax to 1e-3 from 3.4 to 7.0 s and one buckling drag frame at 100k
            # to 22 s; clearing after 3 rejections in a row stalled the 10k relax at
            # 1.3e-5 (full benchmark runs, docs/benchmarks.md)
            self._anderson_state[:2] = 0
        x[:] = g
        self._local = self._local_step(x)

    def _mean_strain(self, x: np.ndarray) -> float:
        e = self.sheet.edges
        length = np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1)
        return float(np.mean(np.abs(length - self.sheet.edge_rest_length)
                             / self.sheet.edge_rest_length))

    # ------------------------------------------------------------------ warm start

    def predict(self, x: np.ndarray, held: np.ndarray) -> bool:
        """Continue the last frame's motion: every stretch link keeps turning as it
        turned over the last frame, and one global step (the PD matrix, grabbed vertices
        at ``held``) finds the positions that fit those turned links best.  Linear
        extrapolation of positions stretches links by the square of their turn angle
        (an edge turning 0.2 rad a frame: 2e-2); turned links keep their length, so the
        prediction carries the last frame's strain over, not more (measured on the
        benchmark's 10k drag: max strain 1e-3 after the prediction, against 6e-3 after
        ``follow_grabbed_moves``; median PD steps to 1e-3 a frame 1 against 11).

        The links continue ``alpha`` of their last turn, alpha = the length of this
        frame's grabbed move over the last frame's (1 for a steady drag); a frame with
        no move (a ``solve``) or one whose move turned away from the last by more than
        60 degrees gets no prediction.  Only when ``x`` is exactly where this solver
        left the last frame (nothing moved the sheet in between, e.g. a shaping step),
        the grab set is unchanged, and the last two frames were finished by the same
        method (PD and Gauss-Newton weight bending differently: the jump between their
        equilibria is no motion to carry on)."""
        prev, self._prev_end = self._prev_end, x.copy()
        kind, self._last_kind = self._last_kind, self._frame_used_gn
        used_gn, self._frame_used_gn = self._frame_used_gn, False  # a new frame starts
        if (prev is None or self._end is None or self._lu is None
                or not np.array_equal(x, self._end)
                or (kind is not None and kind != used_gn)):
            return False
        g = self._grabbed
        last = (x[g] - prev[g]).ravel()
        now = (held - x[g]).ravel()
        n_last, n_now = float(np.linalg.norm(last)), float(np.linalg.norm(now))
        if not (n_last > 1e-12 * self.sheet.size and n_now > 1e-12 * self.sheet.size):
            return False
        if not float(now @ last) > self.PREDICT_MIN_COSINE * n_last * n_now:
            return False  # the drag turned or reversed: the last motion says nothing
        alpha = min(n_now / n_last, 2.0)
        rhs = np.zeros_like(self._rhs)
        n_e = self.sheet.n_edges
        turn = kernels.extrapolated_projections(prev, x, self.sheet.edges,
                                                self.sheet.edge_rest_length,
                                                self._pd_weight[:n_e], self._row, alpha, rhs)
        if not turn <= self.PREDICT_MAX_TURN:
            return False
        y = x.copy()
        y[self._grabbed] = held
        if self._fixed.size:
            rhs -= self._lap_fixed @ y[self._fixed]
        rhs += self._prox * x[self._free_index]
        y[self._free_index] = self._lu.solve(rhs)
        if not np.isfinite(y).all():
            return False
        x[:] = y
        return True

    def iterate(self, x: np.ndarray, iterations: int, tolerance: float = 0.0) -> int:
        done = self._iterate(x, iterations, tolerance)
        self._end = x.copy()  # predict() extrapolates only from a state it left itself
        return done

    def _iterate(self, x: np.ndarray, iterations: int, tolerance: float) -> int:
        if self.n_dof == 0:
            return 0
        edges, erest = self.sheet.edges, self.sheet.edge_rest_length
        done, budget = 0, int(iterations)
        strain = kernels.max_strain(x, edges, erest)
        if self._frame_start:
            self._frame_start = False
            if self._gn_allowed() and self._mean_strain(x) < self.GN_FIRST_MEAN_STRAIN:
                self._phase_pd = False  # a small, local error on a small sheet: GN first
        if self._phase_pd:
            start, start_strain = x.copy(), strain
            self._local = None  # x may have been moved since the last call (targets)
        while self._phase_pd and done < budget:
            if tolerance > 0 and strain < tolerance:
                return done
            if strain < self.switch_strain and self._gn_allowed():
                self._phase_pd = False
                break
            self._anderson_step(x)
            done += 1
            self._pd_count += 1
            strain = self._local[2]  # the local step of the new x measured it
            self._pd_best = min(self._pd_best, strain)
            if not np.isfinite(strain):
                self._phase_pd = False
            elif not self._gn_allowed():
                pass  # nothing better to hand over to
            elif self._pd_count >= self.PD_MAX:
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
            self._frame_used_gn = bool(self._frame_used_gn) or n > 0
            done += n
        return done

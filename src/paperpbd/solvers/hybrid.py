"""hybrid: a projective-dynamics phase, then Gauss-Newton -- a composition of the two.

A frame starts with Anderson-accelerated PD steps (solvers/pd.py), which remove the
global error cheaply but converge only linearly and weight bending differently from
the paper's energy.  Once the strain is below SWITCH_STRAIN or PD stops making
progress, the frame continues with the ``newton`` solver's Gauss-Newton iterations
(same energy and safeguard as ``newton``), which converge fast from a nearly
isometric start -- on sheets of at most GN_MAX_VERTICES vertices; larger sheets stay
with PD, where a factorisation costs too much.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paperpbd.constraints.links import max_strain
from paperpbd.model import Model
from paperpbd.solvers.base import Solver, residual
from paperpbd.solvers.newton import GaussNewtonSolver
from paperpbd.solvers.pd import ProjectiveDynamics
from paperpbd.state import Control, State

#: the frame goes over to Gauss-Newton below this max strain
SWITCH_STRAIN = 1e-4
#: ... or when PD_CHECK PD steps reduce the best max strain by less than this factor
STALL_RATIO = 0.97
PD_CHECK = 20
#: at most this many PD steps per frame before Gauss-Newton takes over
PD_MAX = 400
#: on sheets where Gauss-Newton runs, a frame whose mean edge strain starts below
#: GN_FIRST_MEAN_STRAIN skips the PD phase: a small, local error (a grabbed vertex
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
#: ... except in a long call (a ``solve``: more than PD_MAX iterations asked), where PD
#: hands over to Gauss-Newton once it stops making progress on sheets of up to this
#: many vertices: a few factorisations cost less than thousands of stalled PD steps
#: (a Delaunay 90-degree sector of 1330 vertices closed into a cone: PD alone stalled
#: at strain 1.2e-3 after 3000 steps, 1.0 s; Gauss-Newton reached 6e-7 in 5 steps)
GN_SOLVE_MAX_VERTICES = 20000


@dataclass
class FramePhase:
    """Where the current frame stands."""

    pd: bool = True  # still in the PD phase
    pd_count: int = 0  # PD steps run in this frame
    pd_last: float = np.inf  # best max strain up to the last stall check
    pd_best: float = np.inf  # best max strain of the PD steps so far
    started: bool = False  # the frame's first step call happened
    used_gn: bool = False  # Gauss-Newton ran in this frame


class HybridSolver(Solver):
    """PD steps (``self.pd``), then Gauss-Newton (``self.gn``) on small sheets.

    Attributes:
        switch_strain, stall_ratio: the hand-over rule (SWITCH_STRAIN, STALL_RATIO).
        pd_steps, gn_steps: counts of each kind of step run (for the benchmark).
    """

    name = "hybrid"
    GN_MAX_VERTICES = GN_MAX_VERTICES

    def __init__(self, model: Model):
        super().__init__(model)
        self.pd = ProjectiveDynamics(model)
        self.gn = GaussNewtonSolver(model)
        self.switch_strain = SWITCH_STRAIN
        self.stall_ratio = STALL_RATIO
        self.gn_steps = 0
        self.frame = FramePhase()
        self._long_call = False
        # whether Gauss-Newton finished the frame before the last and the last (None:
        # no frame solved since the grab): PD and Gauss-Newton weight bending
        # differently, so the jump between their equilibria is no motion to carry on
        self._last_used_gn = self._prev_used_gn = None

    @property
    def pd_steps(self) -> int:
        return self.pd.steps

    def energy(self, x: np.ndarray, control: Control | None = None) -> float:
        """The paper's energy (the one Gauss-Newton minimises)."""
        return self.gn.energy(x, control)

    def rebuild(self, control: Control) -> None:
        self._last_used_gn = self._prev_used_gn = None

    def _gn_allowed(self) -> bool:
        n = self.model.n_vertices
        return n <= self.GN_MAX_VERTICES or (self._long_call and n <= GN_SOLVE_MAX_VERTICES)

    def _error(self, x: np.ndarray, control: Control, strain: float) -> float:
        """The frame's convergence measure: max strain, or the rows' error where larger."""
        if not self.model.rows:
            return strain
        r = residual(self, x, control)
        return r if not r <= strain else strain

    def begin_frame(self) -> None:
        self.pd.begin_frame()
        self.frame = FramePhase()

    def predict(self, state: State, control: Control, held: np.ndarray) -> bool:
        self.refresh(control)
        prev = self.pd.remember_start(state, control)
        before, self._prev_used_gn = self._prev_used_gn, self._last_used_gn
        if before is not None and before != self._last_used_gn:
            return False  # the last two frames were finished by different methods
        return self.pd.extrapolate(state.positions, prev, held)

    def step(self, state: State, control: Control, iterations: int,
             tolerance: float = 0.0) -> int:
        self.refresh(control)
        done = self._step(state, control, iterations, tolerance)
        self._last_used_gn = self.frame.used_gn
        self.pd.mark_end(state.positions)
        return done

    def _step(self, state: State, control: Control, iterations: int, tolerance: float) -> int:
        pd, f, x = self.pd, self.frame, state.positions
        self._long_call = int(iterations) > PD_MAX
        self.pd.refresh(control)
        if pd._lu is None:  # nothing is free
            return 0
        edges, erest = self.sheet.edges, self.sheet.edge_rest_length
        done, budget = 0, int(iterations)
        strain = self._error(x, control, max_strain(x, edges, erest))
        if not f.started:
            f.started = True
            if self._gn_allowed() and pd.mean_strain(x) < GN_FIRST_MEAN_STRAIN:
                f.pd = False  # a small, local error on a small sheet: GN first
        if f.pd:
            start, start_strain = x.copy(), strain
            pd.local = None  # x may have been moved since the last call (targets)
        while f.pd and done < budget:
            if tolerance > 0 and strain < tolerance:
                return done
            if strain < self.switch_strain and self._gn_allowed():
                f.pd = False
                break
            pd.anderson_step(x, control)
            done += 1
            f.pd_count += 1
            strain = self._error(x, control, pd.local.strain)  # the local step measured it
            f.pd_best = min(f.pd_best, strain)
            if not np.isfinite(strain):
                f.pd = False
            elif not self._gn_allowed():
                pass  # nothing better to hand over to
            elif f.pd_count >= PD_MAX:
                f.pd = False
            elif f.pd_count % PD_CHECK == 0:
                # max strain oscillates under Anderson mixing: judge progress by the best
                if f.pd_best > self.stall_ratio * f.pd_last:
                    f.pd = False
                f.pd_last = f.pd_best
            if not f.pd and not strain < start_strain:
                x[:] = start  # PD made it worse: hand Gauss-Newton the frame's start
        if done < budget and self._gn_allowed():
            n = self.gn.step(state, control, budget - done, tolerance)
            self.gn_steps += n
            f.used_gn = f.used_gn or n > 0
            done += n
        return done

"""What every solver offers the Simulator, and what they share."""

from __future__ import annotations

import numpy as np

from paperpbd.constraints.links import max_strain
from paperpbd.model import Model
from paperpbd.state import Control, State

#: a frame's default budget (``Solver.frame_budget``): FRAME_ITERATIONS iterations,
#: stopping below FRAME_TOLERANCE -- Gauss-Newton's frames (newton, auto's choice up to
#: HybridSolver.GN_MAX_VERTICES vertices) converge fast, and the figure scenes settle
#: lowest with them; the hybrid solver's PD frames have their own (hybrid.py)
FRAME_ITERATIONS, FRAME_TOLERANCE = 30, 1e-4


class Solver:
    """Moves free vertices to lower the paper energy; grabbed vertices sit at their targets.

    A solver is built from a Model (immutable) and owns its workspace: whatever it
    caches between calls (factorisations, multipliers, Anderson history, the last
    frames for its prediction).  Each call gets the State (positions, moved in place)
    and the Control (grabs and targets, animated row targets and scales: the one
    record of what is grabbed); caches that depend on the grab set are rebuilt when
    ``control.version`` changes.

    Subclasses implement ``step(state, control, iterations, tolerance)``: up to
    ``iterations`` iterations, stopping early once the max edge strain is below
    ``tolerance`` (when > 0); returns how many ran.
    """

    name = "base"

    def __init__(self, model: Model):
        self.model = model
        self.sheet = model.sheet
        self.bend_stiffness = model.bend_stiffness
        self.inv_mass = np.ones(model.n_vertices)
        self._version = None
        self.frames_relaid = 0  # frames that laid a knotted patch again (hybrid.py)

    def refresh(self, control: Control) -> bool:
        """Rebuild what depends on the grab set and row scales, if they changed."""
        if control.version == self._version:
            return False
        self._version = control.version
        self.inv_mass = np.ones(self.model.n_vertices)
        self.inv_mass[control.grabbed] = 0.0
        self.rebuild(control)
        return True

    def rebuild(self, control: Control) -> None:
        """Called by ``refresh`` after the grab set or a row scale changed."""

    def predict(self, state: State, control: Control, held: np.ndarray) -> bool:
        """Warm start of a frame whose grabbed vertices go to ``held`` (G, 3): move the
        positions (the last frame's end) in place, grabbed rows included, and return
        True; or return False and leave them alone (the Simulator then uses its
        generic warm start, ``follow_grabbed_moves``)."""
        return False

    def frame_budget(self) -> tuple[int, float]:
        """(iterations, tolerance) of a frame where the caller sets none: what this
        solver's frames need to end paper on this model."""
        return FRAME_ITERATIONS, FRAME_TOLERANCE

    def begin_frame(self) -> None:
        """Called once before the iterations of a frame."""

    def step(self, state: State, control: Control, iterations: int,
             tolerance: float = 0.0) -> int:  # pragma: no cover - abstract
        raise NotImplementedError


def residual(solver: Solver, x: np.ndarray, control: Control,
             strain: float | None = None) -> float:
    """How far ``x`` is from satisfying the model, in units of edge strain: the larger of
    the max edge strain (``strain``, where the caller has measured it) and every row
    kind's max relative error (crease angle error in radians, seam gap over the mean
    edge); energies (the isometric bending) have none.  A solve's tolerance applies to
    this."""
    s = max_strain(x, solver.sheet.edges, solver.sheet.edge_rest_length) \
        if strain is None else strain
    for kind in solver.model.rows:
        if kind.energy_only:
            continue
        e = kind.error(x, row_weights(kind, control, 1.0), row_target(kind, control))
        s = e if not e <= s else s  # NaN wins
    return float(s)


def row_weights(kind, control: Control, hard: float) -> np.ndarray:
    """(K,) weights of a row kind this frame: its own, scaled by the Control's row
    scale, with hard rows (weight inf) given the solver's ``hard`` weight."""
    w = np.where(np.isinf(kind.weight), hard, kind.weight)
    scale = control.row_scale.get(kind.name)
    return np.ascontiguousarray(w if scale is None else w * scale)


def row_target(kind, control: Control) -> np.ndarray:
    t = control.row_target.get(kind.name)
    return kind.target if t is None else np.ascontiguousarray(t, dtype=np.float64)

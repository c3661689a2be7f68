"""What every solver offers the Simulator."""

from __future__ import annotations

import numpy as np

from paperpbd.sheet import SheetModel


class Solver:
    """Moves free vertices to reduce the paper energy; grabbed vertices sit at their targets.

    Subclasses implement ``iterate(x, iterations, tolerance)``: up to ``iterations``
    iterations on positions ``x`` (N, 3), in place, stopping early once the max edge
    strain is below ``tolerance`` (when > 0); returns how many ran.  ``set_grabbed``
    is called whenever the set of grabbed vertices changes (not when only targets move).
    """

    name = "base"

    def __init__(self, sheet: SheetModel, bend_stiffness: float = 0.05):
        self.sheet = sheet
        self.bend_stiffness = float(bend_stiffness)
        self.inv_mass = np.ones(sheet.n_vertices)

    def set_grabbed(self, grabbed: np.ndarray) -> None:
        self.inv_mass = np.ones(self.sheet.n_vertices)
        self.inv_mass[grabbed] = 0.0

    def predict(self, x: np.ndarray, held: np.ndarray) -> bool:
        """Warm start of a frame whose grabbed vertices go to ``held`` (G, 3): move ``x``
        (N, 3, the last frame's end) in place, grabbed rows included, and return True;
        or return False and leave ``x`` alone (the Simulator then uses its generic
        warm start, ``follow_grabbed_moves``)."""
        return False

    def begin_frame(self) -> None:
        """Called once before the iterations of a frame."""

    def iterate(self, x: np.ndarray, iterations: int, tolerance: float = 0.0) -> int:
        # pragma: no cover - abstract
        raise NotImplementedError

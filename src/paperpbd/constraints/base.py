"""A constraint kind as data: frozen arrays plus the numba residual that reads them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from paperpbd.constraints import rows
from paperpbd.constraints.rows import BILATERAL


def frozen(a, dtype=None) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=dtype)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class RowConstraints:
    """K constraints of one kind, each over ``arity`` vertices with at most ``n_rows`` rows.

    Attributes:
        name: the kind ("crease", "glue", ...), also the key of its per-frame targets
            in the Control.
        verts: (K, A) int64 vertex ids of each constraint.
        params: (K, P) float64 what is fixed per constraint (read by ``residual``).
        target: (K,) float64 the default per-frame target (what a scene animates,
            e.g. a fold angle; the Control may override it each frame).
        weight: (K,) float64 stiffness w of energy 0.5 w c^2 (c in length units);
            the sweeps use compliance 1 / w, and w = inf is a hard constraint.
        mode: constraints.rows.BILATERAL or PUSH_ONLY.
        n_rows: R, the most rows one constraint has.
        residual: the kind's numba residual (see constraints/rows.py).
        scale: (K,) float64 length that turns a row's residual into a relative error
            (a crease's hinge length: its error in radians); None: the Model uses the
            sheet's mean edge length.
        coef: (K, A) float64 for a linear kind (glue), else None: its rows are
            c_d = sum_v coef[k, v] x[verts[k, v], d] for d = 0, 1, 2 (with target 1), so
            a global solver may put them into its matrix instead of its right-hand side.
    """

    name: str
    verts: np.ndarray
    params: np.ndarray
    target: np.ndarray
    weight: np.ndarray
    n_rows: int
    residual: Any
    mode: int = BILATERAL
    scale: np.ndarray | None = None
    coef: np.ndarray | None = None

    def __post_init__(self):
        object.__setattr__(self, "verts", frozen(self.verts, np.int64))
        k = self.verts.shape[0]
        params = np.asarray(self.params, np.float64)
        # (K, P); with K = 0 keep the given column count (reshape cannot infer -1 from 0)
        params = params.reshape(k, -1) if k else params.reshape(0, params.shape[-1]
                                                               if params.ndim == 2 else 0)
        object.__setattr__(self, "params", frozen(params, np.float64))
        object.__setattr__(self, "target", frozen(self.target, np.float64))
        object.__setattr__(self, "weight", frozen(self.weight, np.float64))

    def __len__(self) -> int:
        return int(self.verts.shape[0])

    @property
    def arity(self) -> int:
        return int(self.verts.shape[1])

    def compliance(self, weight: np.ndarray | None = None) -> np.ndarray:
        """(K,) XPBD compliance 1 / w: 0 for hard rows (w = inf), inf for w = 0."""
        w = self.weight if weight is None else np.asarray(weight, np.float64)
        with np.errstate(divide="ignore"):
            return np.where(np.isinf(w), 0.0, 1.0 / w)

    # the four operations every kind offers the solvers (see paperpbd/model.py)

    def project(self, x, inv_mass, lam, weight, iterations, target=None) -> None:
        """``iterations`` XPBD sweeps over the rows; lam: (K, n_rows) multipliers."""
        rows.project_rows(x, inv_mass, self.residual, self.verts, self.params,
                          self.target if target is None else target, self.compliance(weight),
                          self.mode, lam, self.n_rows, iterations)

    def assemble(self, x, weight, dof, slots, data, grad, target=None) -> float:
        return rows.assemble_rows(x, self.residual, self.verts, self.params,
                                  self.target if target is None else target, weight, self.mode,
                                  self.n_rows, dof, slots, data, grad)

    def error(self, x, weight, target=None) -> float:
        """max |c| / scale over the rows that are on (see rows.max_row_error)."""
        return rows.max_row_error(x, self.residual, self.verts, self.params,
                                  self.target if target is None else target, weight, self.mode,
                                  self.n_rows, self.scale)

    def energy(self, x, weight, target=None) -> float:
        return rows.rows_energy(x, self.residual, self.verts, self.params,
                                self.target if target is None else target, weight, self.mode,
                                self.n_rows)

    def pd_rhs(self, x, weight, row, rhs, target=None) -> float:
        """The kind's gradient term of a preconditioned PD step; returns its energy."""
        return rows.accumulate_row_gradients(x, self.residual, self.verts, self.params,
                                             self.target if target is None else target,
                                             weight, self.mode, self.n_rows, row, rhs)

    @property
    def linear(self) -> bool:
        return self.coef is not None

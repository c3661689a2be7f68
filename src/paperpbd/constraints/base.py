"""A constraint kind as data: frozen arrays plus the numba residual that reads them."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from paperpbd.constraints import rows
from paperpbd.constraints.rows import BILATERAL
from paperpbd.core.arrays import frozen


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
        kernels: its cached wrappers of the generic kernels (rows.RowKernels); None
            (a kind made on the fly, e.g. in a test) calls the generic kernels directly.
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
    kernels: Any = None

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

    def _call(self, name: str, *args):
        if self.kernels is not None:
            return getattr(self.kernels, name)(*args)
        generic = {"project": rows.project_rows, "assemble": rows.assemble_rows,
                   "measure": rows.measure_rows}[name]
        return generic(args[0], self.residual, *args[1:])

    def _t(self, target):
        return self.target if target is None else target

    def project(self, x, inv_mass, lam, weight, iterations, target=None) -> None:
        """``iterations`` XPBD sweeps over the rows; lam: (K, n_rows) multipliers."""
        self._call("project", x, inv_mass, self.verts, self.params, self._t(target),
                   self.compliance(weight), self.mode, lam, self.n_rows, iterations)

    def assemble(self, x, weight, dof, slots, data, grad, target=None) -> float:
        return self._call("assemble", x, self.verts, self.params, self._t(target), weight,
                          self.mode, self.n_rows, dof, slots, data, grad)

    def measure(self, x, weight, target=None) -> tuple[float, float]:
        """(energy, max |c| / scale) over the rows that are on (rows.measure_rows)."""
        return self._call("measure", x, self.verts, self.params, self._t(target), weight,
                          self.mode, self.n_rows, self.scale)

    def error(self, x, weight, target=None) -> float:
        return self.measure(x, weight, target)[1]

    def energy(self, x, weight, target=None) -> float:
        return self.measure(x, weight, target)[0]

    def pd_force(self, x, weight, row, force, target=None) -> float:
        """force -= the kind's gradient in the free rows (its Gauss-Newton gradient
        with them as degrees of freedom), for a PD step; returns its energy."""
        dof = np.where(row >= 0, 3 * row, -1).astype(np.int64)
        grad = np.zeros(force.size)
        energy = self.assemble(x, weight, dof, rows.NO_SLOTS, rows.NO_DATA, grad, target)
        force -= grad.reshape(force.shape)
        return energy

    @cached_property  # asked at every PD step (13 us over a 10k sheet's 30k hinges)
    def energy_only(self) -> bool:
        """An energy, not a constraint (the isometric bending): every row's scale is
        infinite, so its residual is never an error a solve drives to zero."""
        return self.scale is not None and bool(np.isinf(self.scale).all())

    @property
    def linear(self) -> bool:
        return self.coef is not None

"""A constraint kind as data: frozen arrays plus the numba residual that reads them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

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
        linear: the residual is affine in x with a constant gradient (glue): a global
            solver may put its rows into its matrix instead of its right-hand side.
    """

    name: str
    verts: np.ndarray
    params: np.ndarray
    target: np.ndarray
    weight: np.ndarray
    n_rows: int
    residual: Any
    mode: int = BILATERAL
    linear: bool = False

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

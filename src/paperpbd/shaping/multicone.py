"""Several cones (paper 4.3): a cone added to a sheet that is already bent.

After one cone the state is 3D, so a second cone cannot be read off it directly.
The paper builds a temporary flat model for the estimate (4.3.1), adds the moves along
the vertex normals, removes the distortion with a mass-spring correction (eq. 9,
4.3.2), and moves only the cone's influence range (4.3.3).

Our estimation model is the rest pattern itself restricted to the influence range:
it is the exact development of the sheet (the 3D state is isometric to it up to the
solver's strain), so it gives the slant c and the angle phi at the apex that the
paper reads off its temporary model, without the distortion that model accumulates.
The cone's moves are computed there, fitted rigidly to it inside the range (least
motion), and carried onto the bent state vertex by vertex: the in-plane part through
the vertex's tangent frame, the out-of-plane part along its printed-side normal.
"""

from __future__ import annotations

import numpy as np

from paperpbd.sheet import SheetModel
from paperpbd.shaping.common import (
    Shaping,
    influence_range,
    lift,
    spring_correction,
    transfer_moves,
)


def estimation_model(sheet: SheetModel, apex: int) -> tuple[np.ndarray, np.ndarray]:
    """The flat model a cone at ``apex`` is estimated on: (positions (N, 3) in the
    pattern frame, influence range (N,) bool)."""
    return lift(sheet.rest), influence_range(sheet, apex)


def fit_onto(shape: np.ndarray, flat: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``shape`` (N, 3) moved by the rigid motion that best fits its ``mask`` part onto
    ``flat`` (Kabsch, no reflection)."""
    src, dst = shape[mask], flat[mask]
    cs, cd = src.mean(0), dst.mean(0)
    u, _, vt = np.linalg.svd((src - cs).T @ (dst - cd))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return (shape - cs) @ rot.T + cd


def add_cone(sheet: SheetModel, positions: np.ndarray, shape: np.ndarray, apex: int,
             targets: np.ndarray, info: dict, correction_iterations: int = 50) -> Shaping:
    """Add the cone ``shape`` (a flat map from ``cone_map``) to a bent state.

    Only vertices in the apex's influence range move; the mass-spring correction then
    runs on them with the rest of the sheet held.
    """
    flat, mask = estimation_model(sheet, apex)
    shape = fit_onto(shape, flat, mask)
    new = transfer_moves(sheet, positions, shape - flat, mask)
    info = dict(info, mode="composed", influence=int(mask.sum()))
    info["correction_strain"] = spring_correction(sheet, new, mask, correction_iterations)
    return Shaping(new, np.asarray(targets, np.float64), info)


def several_cones(sheet: SheetModel, positions: np.ndarray, joins, variant: str = "exact",
                  side: str = "out") -> tuple[np.ndarray, list[dict]]:
    """Apply cones one after another: ``joins`` is a list of (a, b, distance, apex|None).

    The first one on a flat state is placed exactly; the next ones are added (see
    ``add_cone``).  Returns (positions (N, 3), the info dict of each cone).
    """
    from paperpbd.shaping.cone import cone

    x = np.asarray(positions, np.float64).copy()
    infos = []
    for a, b, distance, apex in joins:
        res = cone(sheet, x, a, b, distance=distance, apex=apex, variant=variant, side=side)
        x = res.positions
        infos.append(res.info)
    return x, infos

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

from paperpbd.core.geometry import dihedral_angles, rigid_align
from paperpbd.shaping.common import (
    Shaping,
    components,
    influence_range,
    lift,
    outer_ring,
    spring_correction,
    transfer_moves,
)
from paperpbd.sheet import SheetModel


def estimation_model(sheet: SheetModel, apex: int) -> tuple[np.ndarray, np.ndarray]:
    """The flat model a cone at ``apex`` is estimated on: (positions (N, 3) in the
    pattern frame, influence range (N,) bool)."""
    return lift(sheet.rest), influence_range(sheet, apex)


def fit_onto(shape: np.ndarray, flat: np.ndarray, mask: np.ndarray,
             weight: np.ndarray | None = None) -> np.ndarray:
    """``shape`` (N, 3) moved by the rigid motion that best fits its ``mask`` part onto
    ``flat`` (weighted Kabsch, no reflection)."""
    return rigid_align(shape[mask], flat[mask], shape, None if weight is None else weight[mask])


def bending_weight(sheet: SheetModel, positions: np.ndarray) -> np.ndarray:
    """(N,) float64 weight of each vertex: 1e-3 plus the squared largest dihedral angle
    (radians) of its edges, normalised to a maximum of 1."""
    ang = np.nan_to_num(dihedral_angles(sheet.triangles, sheet.edge_triangles, positions))
    per = np.zeros(sheet.n_vertices)
    np.maximum.at(per, sheet.edges[:, 0], ang)
    np.maximum.at(per, sheet.edges[:, 1], ang)
    per = per ** 2
    top = per.max()
    return 1e-3 + (per / top if top > 0 else per)


def add_cone(sheet: SheetModel, positions: np.ndarray, shape: np.ndarray, apex: int,
             targets: np.ndarray, info: dict, correction_iterations: int = 50) -> Shaping:
    """Add the cone ``shape`` (a flat map from ``cone_map``) to a bent state.

    Only vertices in the apex's influence range move; the mass-spring correction then
    runs on them with the rest of the sheet held.
    """
    flat, mask = estimation_model(sheet, apex)
    # carrying a move through the tangent frames is exact where the state is flat and
    # errs in proportion to the move where it is bent, so fit the cone where it is bent
    shape = fit_onto(shape, flat, mask, bending_weight(sheet, positions))
    new, worst = add_moves(sheet, positions, flat, shape, mask, correction_iterations)
    info = dict(info, mode="composed", influence=int(mask.sum()), correction_strain=worst)
    return Shaping(new, np.asarray(targets, np.float64), info)


def add_moves(sheet: SheetModel, positions: np.ndarray, source: np.ndarray,
              target: np.ndarray, mask: np.ndarray, correction_iterations: int = 50
              ) -> tuple[np.ndarray, float]:
    """Carry the moves source -> target (two flat maps, N x 3) onto ``positions``.

    Moves apply to ``mask`` vertices (transfer_moves), the mass-spring correction
    (eq. 9) runs on them, and the parts outside the mask follow rigidly.
    Returns (new positions, the correction's last max |d| / rest).
    """
    new = transfer_moves(sheet, positions, target - source, mask, source=source)
    worst = spring_correction(sheet, new, mask, correction_iterations)
    follow_rigidly(sheet, positions, new, ~mask)
    return new, worst


class Continuation:
    """A shaping applied in small steps to a bent sheet (a shaped drag, frame by frame).

    Each call carries the moves from the previous step's flat map to this step's onto
    the current (solved) state, so every move is small and the frame transfer stays
    accurate however bent the sheet already is.  ``mask`` is the range that moves
    (a cone's influence range; everything for a cylinder).
    """

    def __init__(self, sheet: SheetModel, mask: np.ndarray, start: np.ndarray,
                 positions: np.ndarray):
        self.sheet = sheet
        self.mask = mask
        # each step's moves are small, so the bending weight buys nothing here: on
        # fig14_darts.json uniform weights end at strain 2.0e-4 / largest dihedral 71
        # degrees, bending weights at 2.9e-4 / 83 degrees
        self.weight = np.ones(sheet.n_vertices)
        self.previous = fit_onto(start, lift(sheet.rest), mask, self.weight)

    def advance(self, positions: np.ndarray, shape: np.ndarray, iterations: int = 20
                ) -> tuple[np.ndarray, float]:
        shape = fit_onto(shape, self.previous, self.mask, self.weight)
        new, worst = add_moves(self.sheet, positions, self.previous, shape, self.mask,
                               iterations)
        self.previous = shape
        return new, worst


def follow_rigidly(sheet: SheetModel, before: np.ndarray, after: np.ndarray,
                   hidden: np.ndarray) -> None:
    """Move each connected group of ``hidden`` vertices rigidly with the vertices next to
    it, in place on ``after``.

    The paper leaves vertices outside the influence range where they are, which tears
    the sheet wherever a hidden part hangs from the range (the solver has to stitch it
    back); carrying the part along with the best rigid motion of its neighbours keeps
    it whole and keeps its own shape.
    """
    count, label = components(sheet, hidden)
    for g in range(count):
        members = np.flatnonzero(label == g)
        ring = outer_ring(sheet, members, hidden)
        if ring.size == 0:
            continue
        after[members] = rigid_align(before[ring], after[ring], before[members])

"""How results are judged (SPEC section 7): strain, residuals, smoothness, shape error."""

from __future__ import annotations

import numpy as np

from paperpbd.core import geometry
from paperpbd.core.geometry import rigid_align
from paperpbd.sheet import SheetModel

__all__ = ["dihedral_angles", "edge_strain", "grab_residual", "rigid_align", "shape_error",
           "strain_summary"]


def edge_strain(sheet: SheetModel, positions: np.ndarray) -> np.ndarray:
    """(E,) | |x_i - x_j| - L | / L over mesh edges."""
    return geometry.edge_strain(positions, sheet.edges, sheet.edge_rest_length)


def strain_summary(sheet: SheetModel, positions: np.ndarray) -> dict[str, float]:
    s = edge_strain(sheet, positions)
    return {"max_strain": float(s.max()), "rms_strain": float(np.sqrt(np.mean(s ** 2)))}


def grab_residual(positions: np.ndarray, grabbed: np.ndarray, targets: np.ndarray) -> float:
    """Max distance of grabbed vertices to their targets (0 with nothing grabbed)."""
    if len(grabbed) == 0:
        return 0.0
    return float(np.linalg.norm(positions[grabbed] - targets, axis=1).max())


def dihedral_angles(sheet: SheetModel, positions: np.ndarray) -> np.ndarray:
    """(E,) unsigned angle in radians between the normals of the two triangles of each
    interior edge (0 = flat); NaN on boundary edges."""
    return geometry.dihedral_angles(sheet.triangles, sheet.edge_triangles, positions)


def shape_error(positions: np.ndarray, exact: np.ndarray, size: float) -> dict[str, float]:
    """RMS and max vertex distance to the exact shape, relative to the sheet size."""
    d = np.linalg.norm(positions - exact, axis=1)
    return {"rms_shape_error": float(np.sqrt(np.mean(d ** 2)) / size),
            "max_shape_error": float(d.max() / size)}


def assembly_summary(model, control, positions: np.ndarray) -> dict:
    """Pieces, creases and seams of a model and how closed they are: ``max_seam_gap``
    (largest distance between glued points of the seams glued so far), and
    ``max_crease_error_deg`` (largest difference between a crease's fold angle and its
    target this frame)."""
    from paperpbd.constraints.glue import GLUE_SEAM

    out = {"pieces": int(model.sheet.n_pieces), "creases": 0, "seams": 0,
           "max_seam_gap": 0.0, "max_crease_error_deg": 0.0}
    crease = model.row("crease")
    if crease is not None:
        out["creases"] = len(crease)
        _, _, err = crease_errors(model, control, positions)
        out["max_crease_error_deg"] = float(np.degrees(err.max())) if len(err) else 0.0
    glue = model.row("glue")
    if glue is not None:
        out["seams"] = int(len(np.unique(glue.params[:, GLUE_SEAM])))
        gaps = seam_gaps(model, control, positions)
        out["max_seam_gap"] = float(np.nanmax(gaps)) if np.isfinite(gaps).any() else 0.0
    return out


def crease_errors(model, control, positions: np.ndarray) \
        -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K,) fold angle, its target this frame and their difference (radians, >= 0) of
    each crease constraint (empty without creases); an unsigned crease's difference
    is that of the magnitudes."""
    from paperpbd.constraints.crease import fold_angle

    crease = model.row("crease")
    if crease is None:
        return np.empty(0), np.empty(0), np.empty(0)
    target = np.asarray(control.row_target.get("crease", crease.target), np.float64)
    theta = fold_angle(positions, crease.verts)
    err = np.abs(np.angle(np.exp(1j * (theta - target))))
    unsigned = crease.params[:, 1] > 0
    err[unsigned] = np.abs(np.abs(theta[unsigned]) - np.abs(target[unsigned]))
    return theta, target, err


def seam_gaps(model, control, positions: np.ndarray) -> np.ndarray:
    """(K,) distance of each glue constraint's vertex from its partner point, NaN where
    the constraint is not glued yet (empty without glue)."""
    from paperpbd.constraints.glue import glue_gaps

    glue = model.row("glue")
    if glue is None:
        return np.empty(0)
    on = control.row_scale.get("glue", np.ones(len(glue))) > 0
    return np.where(on, glue_gaps(positions, glue), np.nan)

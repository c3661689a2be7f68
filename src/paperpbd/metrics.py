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

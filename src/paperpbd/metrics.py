"""How results are judged (SPEC section 7): strain, residuals, smoothness, shape error."""

from __future__ import annotations

import numpy as np

from paperpbd.sheet import SheetModel


def edge_strain(sheet: SheetModel, positions: np.ndarray) -> np.ndarray:
    """(E,) | |x_i - x_j| - L | / L over mesh edges."""
    e = sheet.edges
    length = np.linalg.norm(positions[e[:, 0]] - positions[e[:, 1]], axis=1)
    return np.abs(length - sheet.edge_rest_length) / sheet.edge_rest_length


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
    t = sheet.triangles
    p = positions
    fn = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    out = np.full(sheet.n_edges, np.nan)
    two = sheet.edge_triangles[:, 1] >= 0
    a, b = fn[sheet.edge_triangles[two, 0]], fn[sheet.edge_triangles[two, 1]]
    out[two] = np.arccos(np.clip((a * b).sum(1), -1.0, 1.0))
    return out


def shape_error(positions: np.ndarray, exact: np.ndarray, size: float) -> dict[str, float]:
    """RMS and max vertex distance to the exact shape, relative to the sheet size."""
    d = np.linalg.norm(positions - exact, axis=1)
    return {"rms_shape_error": float(np.sqrt(np.mean(d ** 2)) / size),
            "max_shape_error": float(d.max() / size)}


def rigid_align(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``source`` moved by the rotation and translation that best fit it to ``target``
    (Kabsch, no reflection)."""
    cs, ct = source.mean(0), target.mean(0)
    h = (source - cs).T @ (target - ct)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return (source - cs) @ r.T + ct

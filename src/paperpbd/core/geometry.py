"""Geometry every layer shares: the rigid fit, rotations, normals, strain, dihedral angles.

Plain numpy, no paperpbd imports: everything above (the sheet model, the simulator's
warm start, shaping, metrics, rendering) calls these instead of writing its own.
Points are (N, 3) float64 unless a docstring says otherwise.
"""

from __future__ import annotations

import numpy as np

#: a cross-covariance whose second singular value is below this fraction of its first
#: counts as rank one (the points, or their targets, lie on a line): the rotation about
#: that line is then undetermined and ``rigid_fit`` takes the smallest one.  1e-9 is
#: the relative size of the noise a solved sheet leaves on a straight row of vertices
#: (solver strain 1e-9 and below), far above float64 rounding (1e-16)
COLLINEAR_TOLERANCE = 1e-9
#: unit vectors closer to parallel than this (|u x v|) count as parallel
PARALLEL_TOLERANCE = 1e-12


# ---------------------------------------------------------------------------- rotations


def cross_matrix(k: np.ndarray) -> np.ndarray:
    """(3, 3) the matrix K with K v = k x v."""
    return np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about the unit vector ``axis`` (Rodrigues)."""
    kx = cross_matrix(axis)
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * (kx @ kx)


def perpendicular(u: np.ndarray) -> np.ndarray:
    """(3,) a unit vector perpendicular to the non-zero vector ``u``."""
    w = np.eye(3)[np.argmin(np.abs(u))]
    p = np.cross(u, w)
    return p / np.linalg.norm(p)


def rotation_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, 3) the smallest rotation taking unit vector ``u`` to unit vector ``v``.

    Opposite vectors: the half turn about ``perpendicular(u)`` (any perpendicular axis
    is as small; this one is fixed by ``u`` alone)."""
    w = np.cross(u, v)
    c = float(np.dot(u, v))
    s = float(np.linalg.norm(w))
    if s < PARALLEL_TOLERANCE:
        if c > 0:
            return np.eye(3)
        p = perpendicular(u)
        return 2.0 * np.outer(p, p) - np.eye(3)
    kx = cross_matrix(w / s)
    return np.eye(3) + s * kx + (1 - c) * (kx @ kx)


# ---------------------------------------------------------------------------- rigid fit


def rigid_fit(source: np.ndarray, target: np.ndarray,
              weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The proper rigid motion (R, t) that best maps ``source`` onto ``target``.

    Minimises sum_i w_i |R s_i + t - d_i|^2 over rotations R (det +1, never a
    reflection) and translations t: the weighted Kabsch fit.  t puts the weighted
    centroid of the source on the target's.

    Args:
        source, target: (K, 3) float64 corresponding points.
        weights: (K,) float64 >= 0, or None for equal weights.

    Returns:
        R (3, 3) and t (3,), with ``target ~ source @ R.T + t``.

    Degenerate cases, each with a definite answer:
        * K = 0 (or all weights 0): the identity.
        * K = 1: the translation onto the target point (R = I).
        * the source or the target on one line (K = 2 always; a straight row of
          vertices; a sheet folded flat onto a line): only the line's direction is
          determined, so R is the smallest rotation taking the source's line to the
          direction sum_i w_i (s_i . u) d_i that fits best (``rotation_between``);
          the rotation about the line is left out.  Identity when even that
          direction vanishes (all targets at one point).
        * otherwise (a planar or spatial cloud on both sides): Kabsch, whose rotation
          is unique; a planar pair (a flat sheet) is fitted without reflection
          through the sign fix of the third singular direction.
    """
    src = np.asarray(source, np.float64).reshape(-1, 3)
    dst = np.asarray(target, np.float64).reshape(-1, 3)
    w = np.ones(len(src)) if weights is None else np.asarray(weights, np.float64)
    total = float(w.sum()) if len(src) else 0.0
    if total <= 0:
        return np.eye(3), np.zeros(3)
    w = w / total
    cs, cd = w @ src, w @ dst
    a, b = src - cs, dst - cd
    h = (w[:, None] * a).T @ b
    u, sing, vt = np.linalg.svd(h)
    if sing[0] <= 0:  # one point, or every point (or target) at one spot
        rot = np.eye(3)
    elif sing[1] <= COLLINEAR_TOLERANCE * sing[0]:
        # rank one: h = s u1 v1^T, and every R with R u1 = v1 fits equally well
        rot = rotation_between(u[:, 0], vt[0])
    else:
        d = np.sign(np.linalg.det(vt.T @ u.T))
        rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return rot, cd - cs @ rot.T


def rigid_align(source: np.ndarray, target: np.ndarray, points: np.ndarray | None = None,
                weights: np.ndarray | None = None) -> np.ndarray:
    """``points`` (default ``source``), (P, 3), moved by ``rigid_fit(source, target,
    weights)``."""
    rot, t = rigid_fit(source, target, weights)
    p = source if points is None else points
    return np.asarray(p, np.float64) @ rot.T + t


# ---------------------------------------------------------------------------- normals


def face_normals(triangles: np.ndarray, positions: np.ndarray, unit: bool = False) -> np.ndarray:
    """(M, 3) float64 normals of the triangles (M, 3): (x1 - x0) x (x2 - x0), twice the
    area long, or of unit length with ``unit`` (a degenerate triangle gives NaN then).
    On the printed side: the side facing +z for a counter-clockwise pattern triangle."""
    p, t = positions, triangles
    fn = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    if unit:
        fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    return fn


def vertex_normals(triangles: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """(N, 3) float64 unit vertex normals on the printed side: the area-weighted sum of
    the normals of the vertex's triangles, normalised (zero where that sum is zero)."""
    fn = face_normals(triangles, positions)
    vn = np.zeros_like(np.asarray(positions, np.float64))
    for k in range(3):
        np.add.at(vn, triangles[:, k], fn)
    norm = np.linalg.norm(vn, axis=1, keepdims=True)
    return vn / np.where(norm > 0, norm, 1.0)


def dihedral_angles(triangles: np.ndarray, edge_triangles: np.ndarray,
                    positions: np.ndarray) -> np.ndarray:
    """(E,) float64 unsigned angle (radians) between the unit normals of the two
    triangles of each edge (0 = flat); NaN where ``edge_triangles`` (E, 2) has -1 (a
    boundary edge)."""
    fn = face_normals(triangles, positions, unit=True)
    out = np.full(edge_triangles.shape[0], np.nan)
    two = edge_triangles[:, 1] >= 0
    a, b = fn[edge_triangles[two, 0]], fn[edge_triangles[two, 1]]
    out[two] = np.arccos(np.clip((a * b).sum(1), -1.0, 1.0))
    return out


# ---------------------------------------------------------------------------- strain


def edge_lengths(positions: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(E,) float64 |x_i - x_j| of the edges (E, 2); positions (N, 2) or (N, 3)."""
    return np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1)


def edge_strain(positions: np.ndarray, edges: np.ndarray, rest_length: np.ndarray) -> np.ndarray:
    """(E,) float64 | |x_i - x_j| - L | / L of the edges (E, 2) with rest lengths L (E,)."""
    return np.abs(edge_lengths(positions, edges) - rest_length) / rest_length


def fold_angle(x: np.ndarray, verts: np.ndarray) -> np.ndarray:
    """(K,) float64 signed fold angles in radians of the hinges ``verts`` (K, 4) at
    positions ``x`` (N, 3): FOLD's convention, valley > 0, for hinge (i, j) with wing k
    in triangle (i, j, k) and l in (j, i, l), both counter-clockwise in the pattern
    (constraints/crease.py); NaN where a wing is degenerate."""
    x = np.asarray(x, np.float64)
    v = np.asarray(verts, np.int64).reshape(-1, 4)
    xi, xj, xk, xl = (x[v[:, q]] for q in range(4))
    e = xj - xi
    na = np.cross(e, xk - xi)
    nb = np.cross(xl - xi, e)
    el = np.linalg.norm(e, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.einsum("ij,ij->i", np.cross(nb, na), e) / el
        theta = np.arctan2(s, np.einsum("ij,ij->i", na, nb))
    bad = (el == 0) | ~(np.einsum("ij,ij->i", na, na) > 0) | ~(np.einsum("ij,ij->i", nb, nb) > 0)
    theta[bad] = np.nan
    return theta

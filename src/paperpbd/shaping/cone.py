"""Cone processing (paper 4.2): close the sheet about an apex on its boundary.

Polar coordinates (l, psi) about the apex, psi measured through the sheet from the
direction of A (so B sits at psi = phi, the sheet's angle between A and B at the apex).

Variants:
* ``exact``: the isometric cone map.  A point (l, psi) goes to slant distance l on a
  cone of half-angle beta, azimuth psi / sin(beta) (= psi c / r').  sin(beta) is
  solved so that A and B are at the requested distance: sin(beta) = phi / (2 pi)
  (r' = r = S / (pi c)) when they meet, 1 (flat) at their rest distance
  (``exact_sin_beta``).  On a mesh we use its discrete form (``exact_pyramid``): the
  rays through the vertices keep their angles, so a sector meshed along rays keeps
  every edge length exactly; sin(beta) tends to the smooth one as the mesh is refined.
* ``paper``: eq. 6-8 as written.  c = |A - apex|, S = c^2 phi / 2, r = S / (pi c),
  h = sqrt(c^2 - r^2); height Z = h - (h / c) l (eq. 6), distance from the axis
  L = (r / c) l (eq. 7), and the rotation about the axis D = S_f theta_R (1 -
  theta_O / theta_B) (eq. 8) with theta_B = phi / 2 (constraint point to bisector),
  theta_O the vertex's angle from its constraint point and theta_R = pi - phi / 2
  (the turn that brings a constraint point to the meeting line).  The paper leaves
  S_f undefined: we take the S_f in [0, 1] that puts A and B at the requested
  distance on the paper's cone (S_f = 1 when they meet, where eq. 6-8 give the exact
  cone).  Heights and radii stay those of the closed cone, so a partly closed paper
  cone is not isometric.

Apex search: the paper's rule (vertex nearest the midpoint of the shorter boundary
path between A and B) is tried first and kept when it is valid: the boundary leaves
the apex straight towards A on one side and towards B on the other (A and B lie on
the two boundary edges at the apex, so the sheet's wedge there is the angle phi that
closes), the two boundary paths to be joined have equal length, and the apex sees A
and B inside the sheet.  For a narrow sector the shorter path is the outer arc and its
midpoint fails the first test; then every boundary vertex is tried and the valid one
with the shortest paths is taken.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from paperpbd.core.geometry import face_normals, rigid_align
from paperpbd.shaping.common import (
    SIDES,
    VARIANTS,
    Shaping,
    ShapingError,
    boundary_corners,
    check_choice,
    check_pair,
    is_flat,
    pair_targets,
    place,
    resolve_targets,
    segments_cross,
)
from paperpbd.shaping.multicone import add_cone
from paperpbd.sheet import SheetModel

#: relative tolerance on "equal length" of the two joined boundary paths
LENGTH_TOLERANCE = 0.01
#: radians between a boundary edge at the apex and the direction to A (or B)
DIRECTION_TOLERANCE = 1e-3


# ---------------------------------------------------------------------------- apex


def _loop_of(sheet: SheetModel, v: int) -> tuple[np.ndarray, int] | None:
    for loop in sheet.boundary_loops:
        hit = np.flatnonzero(loop == v)
        if hit.size:
            return np.asarray(loop), int(hit[0])
    return None


def _path_length(rest: np.ndarray, loop: np.ndarray, i: int, j: int) -> float:
    """Boundary length from loop[i] forward to loop[j]."""
    n = len(loop)
    k = (j - i) % n
    idx = loop[(i + np.arange(k + 1)) % n]
    return float(np.linalg.norm(np.diff(rest[idx], axis=0), axis=1).sum())


def _direction_errors(rest: np.ndarray, loop: np.ndarray, at: np.ndarray, a: int,
                      b: int) -> tuple[np.ndarray, np.ndarray]:
    """For the loop vertices at positions ``at``: (error, A forward) -- the angle sum
    between the two boundary edges at the vertex and the directions to A and B, the
    better of the two ways round, and whether A lies forward along the loop in it."""
    n = len(loop)
    q = rest[loop[at]]

    def angle(u, v):
        nu, nv = np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.einsum("ij,ij->i", u, v) / (nu * nv)
        return np.where((nu == 0) | (nv == 0), np.pi, np.arccos(np.clip(cos, -1.0, 1.0)))

    to_next, to_prev = rest[loop[(at + 1) % n]] - q, rest[loop[(at - 1) % n]] - q
    fwd_a = angle(to_next, rest[a] - q) + angle(to_prev, rest[b] - q)
    fwd_b = angle(to_next, rest[b] - q) + angle(to_prev, rest[a] - q)
    return np.minimum(fwd_a, fwd_b), fwd_a <= fwd_b


def apex_check(sheet: SheetModel, apex: int, a: int, b: int) -> dict:
    """How well ``apex`` serves as the apex of a cone joining A and B.

    Returns a dict: valid (bool), direction_error (rad: boundary edges at the apex vs the
    directions to A and B), length_mismatch (relative difference of the two boundary
    paths apex->A and apex->B), visible (segments apex-A and apex-B inside the sheet).
    """
    rest = sheet.rest
    found = _loop_of(sheet, apex)
    out = {"apex": int(apex), "valid": False, "direction_error": np.pi,
           "length_mismatch": np.inf, "visible": False}
    if found is None or apex in (a, b):
        return out
    loop, i = found
    ia, ib = _loop_of(sheet, a), _loop_of(sheet, b)
    if ia is None or ib is None or not np.array_equal(ia[0], loop) \
            or not np.array_equal(ib[0], loop):
        return out
    q = rest[apex]
    errors, forward = _direction_errors(rest, loop, np.array([i]), a, b)
    err = errors[0]
    if forward[0]:  # A lies forward along the boundary, B backward
        la, lb = _path_length(rest, loop, i, ia[1]), _path_length(rest, loop, ib[1], i)
    else:
        la, lb = _path_length(rest, loop, ia[1], i), _path_length(rest, loop, i, ib[1])
    vis = ~segments_cross(sheet, np.stack([q, q]), rest[[a, b]], p_vertex=apex,
                          q_vertex=[a, b])
    out.update(direction_error=float(err),
               length_mismatch=float(abs(la - lb) / max(la, lb, 1e-300)),
               visible=bool(vis.all()), path_a=la, path_b=lb)
    out["valid"] = bool(err <= 2 * DIRECTION_TOLERANCE and
                        out["length_mismatch"] <= LENGTH_TOLERANCE and out["visible"])
    return out


def paper_apex(sheet: SheetModel, a: int, b: int) -> int:
    """The paper's rule: the vertex of the shorter boundary path between A and B nearest
    the midpoint (by length) of that path."""
    rest = sheet.rest
    fa, fb = _loop_of(sheet, a), _loop_of(sheet, b)
    if fa is None or fb is None:
        raise ShapingError(f"cone: constraint points {a} and {b} must lie on the sheet's "
                           "boundary (or name the apex)")
    loop, ia = fa
    if not np.array_equal(fb[0], loop):
        raise ShapingError(f"cone: constraint points {a} and {b} lie on different boundary "
                           "loops (name the apex)")
    ib = fb[1]
    n = len(loop)
    paths = []
    for i, j in ((ia, ib), (ib, ia)):
        idx = loop[(i + np.arange((j - i) % n + 1)) % n]
        seg = np.linalg.norm(np.diff(rest[idx], axis=0), axis=1)
        paths.append((seg.sum(), idx, seg))
    total, idx, seg = min(paths, key=lambda p: p[0])
    cum = np.r_[0.0, np.cumsum(seg)]
    k = int(np.clip(np.searchsorted(cum, total / 2) - 1, 0, len(seg) - 1))
    frac = (total / 2 - cum[k]) / seg[k] if seg[k] > 0 else 0.0
    mid = rest[idx[k]] + frac * (rest[idx[k + 1]] - rest[idx[k]])
    inner = idx[1:-1] if len(idx) > 2 else idx
    return int(inner[np.argmin(np.linalg.norm(rest[inner] - mid, axis=1))])


def find_apex(sheet: SheetModel, a: int, b: int) -> tuple[int, dict]:
    """The cone apex for joining A and B: the paper's choice when valid, else the
    valid boundary vertex with the shortest joined paths.  Returns (apex, report)."""
    first = paper_apex(sheet, a, b)
    check = apex_check(sheet, first, a, b)
    report = {"rule": "paper", "paper_apex": first, **check}
    if check["valid"]:
        return first, report
    loop = _loop_of(sheet, a)[0]
    # only vertices whose boundary edges point at A and B can be valid: the full check
    # (paths, visibility) on those (a 1.3k-vertex sector: 130 checks took 49 ms)
    errors = _direction_errors(sheet.rest, loop, np.arange(len(loop)), a, b)[0]
    best = None
    for v in loop[errors <= 2 * DIRECTION_TOLERANCE]:
        c = apex_check(sheet, int(v), a, b)
        if c["valid"] and (best is None or c["path_a"] + c["path_b"] <
                           best["path_a"] + best["path_b"]):
            best = c
    if best is None:
        report["rule"] = "paper (no valid apex: the cone cannot close exactly)"
        return first, report
    return best["apex"], {"rule": "fallback", "paper_apex": first, **best}


# ---------------------------------------------------------------------------- maps


def apex_angle(sheet: SheetModel, apex: int, a: int, b: int) -> float:
    """phi: the sheet's angle (radians) at ``apex`` between the directions to A and B,
    measured through the sheet (the angle a cone about that apex closes)."""
    return _polar(sheet, apex, a, b)[2]


def apex_point(sheet: SheetModel, apex) -> tuple[np.ndarray, int | None]:
    """The apex as a pattern point (2,) and its vertex (None for a point off the mesh's
    vertices: a frustum's apex, outside the sheet)."""
    if np.ndim(apex) == 0:
        return np.asarray(sheet.rest[int(apex)], np.float64), int(apex)
    q = np.asarray(apex, np.float64).reshape(-1)
    if q.shape != (2,) or not np.isfinite(q).all():
        raise ShapingError(f"cone: an apex point must be 2 finite pattern coordinates, "
                           f"got {np.asarray(apex).tolist()}")
    # inside a triangle the sheet surrounds the point: no wedge to close about it
    t = np.asarray(sheet.rest, np.float64)[sheet.triangles]
    d0, d1, p = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0], q - t[:, 0]
    det = d0[:, 0] * d1[:, 1] - d0[:, 1] * d1[:, 0]
    u = (p[:, 0] * d1[:, 1] - p[:, 1] * d1[:, 0]) / det
    v = (d0[:, 0] * p[:, 1] - d0[:, 1] * p[:, 0]) / det
    eps = 1e-9
    hit = np.flatnonzero((u > eps) & (v > eps) & (u + v < 1 - eps))
    if hit.size:
        raise ShapingError(f"cone: the apex point {q.tolist()} lies inside the sheet "
                           f"(triangle {int(hit[0])}); a cone's apex is a boundary vertex or "
                           "a point off the sheet")
    return q, None


#: the angular slack (rad) of a vertex on the ray the angles about a cone's apex start
#: from.  A dart's far end lies on the same line as the apex's boundary neighbour; with
#: coordinates rounded in the pattern file (6 decimals in assets/patterns/
#: dart_disk.obj) its angle came out -1e-6 rad, a full turn, and the cone closed the
#: 24-degree dart's gap instead of the sheet's 336 degrees (strain 0.83 in the map;
#: fig14_darts.json's fifth dart folded the sheet 179 degrees in its paper variant).
#: Rounding to 1e-6 at 0.1 from the apex turns a direction by 1e-5 rad
RAY_ANGLE_TOLERANCE = 1e-4


def _gap_start(rel: np.ndarray, dist: np.ndarray, size: float) -> np.ndarray:
    """(2,) the direction that starts the sheet's angular range seen from an apex
    point: the end of the widest empty angle between directions to the vertices (the
    sheet seen from a point outside it spans less than a full turn)."""
    keep = dist > 1e-12 * size
    ang = np.sort(np.arctan2(rel[keep, 1], rel[keep, 0]))
    if ang.size == 0:
        return np.array([1.0, 0.0])
    gaps = np.diff(np.r_[ang, ang[0] + 2 * np.pi])
    t = ang[(int(np.argmax(gaps)) + 1) % ang.size]
    return np.array([np.cos(t), np.sin(t)])


def _polar(sheet: SheetModel, apex, a: int, b: int):
    """(l (N,), psi (N,), phi, e1 (2,), e2 (2,), orient) about the apex (a vertex, or a
    pattern point (2,)): slant distance and angle psi through the sheet from A's
    direction, the angle phi of B, the pattern-plane axes of the local frame and its
    orientation (+1 or -1)."""
    rest = sheet.rest
    q, vertex = apex_point(sheet, apex)
    rel = rest - q
    dist = np.linalg.norm(rel, axis=1)
    if vertex is None:
        start = _gap_start(rel, dist, sheet.size)
    else:
        corners = boundary_corners(sheet)
        row = np.flatnonzero(corners[:, 1] == vertex)
        start = rest[corners[row[0], 2]] - q if row.size else rest[a] - q

    def ccw(vec):
        ang = np.arctan2(start[0] * vec[..., 1] - start[1] * vec[..., 0], vec @ start)
        # a vertex on the start ray, to within RAY_ANGLE_TOLERANCE, is at angle 0, not
        # a full turn (RAY_ANGLE_TOLERANCE's note)
        ang = np.where(ang < -RAY_ANGLE_TOLERANCE, ang + 2 * np.pi, np.maximum(ang, 0.0))
        return ang

    raw = ccw(rel)
    raw[dist <= 1e-12 * sheet.size] = 0.0  # the apex itself (a vertex there)
    pa, pb = raw[a], raw[b]
    if pa <= pb:
        psi, phi, orient = raw - pa, pb - pa, 1.0
    else:
        psi, phi, orient = pa - raw, pa - pb, -1.0
    e1 = rel[a] / dist[a]
    e2 = orient * np.array([-e1[1], e1[0]])
    return dist, psi, float(phi), e1, e2, orient


def _to_pattern(local: np.ndarray, q: np.ndarray, e1, e2, orient) -> np.ndarray:
    out = np.empty_like(local)
    out[:, :2] = q + np.outer(local[:, 0], e1) + np.outer(local[:, 1], e2)
    out[:, 2] = orient * local[:, 2]  # local e3 = e1 x e2 = orient * z
    return out


def _side_sign(sheet: SheetModel, shape: np.ndarray, apex_pos: np.ndarray,
               axis: np.ndarray, region: np.ndarray | None = None) -> float:
    """+1 when the printed side of ``shape`` faces away from the axis, -1 towards it
    (over the triangles with every vertex in ``region`` (N,) bool, when given)."""
    tri = sheet.triangles if region is None else \
        sheet.triangles[np.asarray(region, bool)[sheet.triangles].all(1)]
    fn = face_normals(tri, shape)
    rel = shape[tri].mean(1) - apex_pos
    radial = rel - np.outer(rel @ axis, axis)
    return float(np.sign((fn * radial).sum()))


def exact_sin_beta(la: float, lb: float, phi: float, chord: float) -> float:
    """sin(beta) of the smooth isometric cone on which A (slant la) and B (slant lb, angle
    phi from A in the pattern) are ``chord`` apart; clamped to [phi / 2 pi, 1]."""
    return _solve_sin_beta(la, lb, lambda sb: phi / sb, phi / (2 * np.pi), chord)


def _solve_sin_beta(la, lb, azimuth_of_b, lo, chord) -> float:
    def dist(sb):
        c = np.cos(azimuth_of_b(sb))
        return np.sqrt(max(sb * sb * (la * la + lb * lb - 2 * la * lb * c)
                           + (1 - sb * sb) * (la - lb) ** 2, 0.0))

    if chord >= dist(1.0):
        return 1.0
    if chord <= dist(lo):
        return lo
    return float(brentq(lambda sb: dist(sb) - chord, lo, 1.0, xtol=1e-15, rtol=1e-15))


def exact_pyramid(knots: np.ndarray, la: float, lb: float, chord: float
                  ) -> tuple[float, np.ndarray]:
    """The discrete isometric cone: rays at the sorted pattern angles ``knots`` (0 = A's,
    last = B's) keep the angle between consecutive ones, on a cone of half-angle beta,
    so the flat wedges between rays are carried over unchanged.  Consecutive rays
    Delta psi apart get azimuths 2 arcsin(sin(Delta psi / 2) / sin(beta)) apart.

    Returns (sin beta, azimuth of every knot); sin beta solves |A - B| = chord
    (A and B meet when the azimuths add up to a full turn).
    """
    dpsi = np.diff(knots)
    half = np.sin(dpsi / 2)

    def spread(sb):
        return np.r_[0.0, np.cumsum(2 * np.arcsin(np.minimum(half / sb, 1.0)))]

    lo = float(half.max()) if half.size else 1.0
    if spread(lo)[-1] >= 2 * np.pi:
        lo = brentq(lambda sb: spread(sb)[-1] - 2 * np.pi, lo, 1.0, xtol=1e-15, rtol=1e-15)
    sb = _solve_sin_beta(la, lb, lambda x: spread(x)[-1], lo, chord)
    return sb, spread(sb)


def cone_map(sheet: SheetModel, a: int, b: int, apex, distance: float,
             variant: str = "exact", side: str = "out",
             region: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """The sheet closed into a cone as a flat map (N, 3) in the pattern frame (apex and
    A's ray fixed) and a dict of cone parameters.  ``apex``: a vertex, or a pattern
    point (2,) (off the sheet: a frustum).  ``region`` (N,) bool: only these vertices
    are mapped with care (the exact map's rays are theirs); the others' rows are
    computed but mean nothing."""
    check_choice(variant, VARIANTS, "cone variant")
    check_choice(side, SIDES, "cone side")
    check_pair(sheet, a, b)
    q, vertex = apex_point(sheet, apex)
    name = f"apex {vertex}" if vertex is not None else f"apex point {q.tolist()}"
    if vertex is not None and vertex in (a, b):
        raise ShapingError(f"cone: the apex {vertex} is a constraint point")
    dist, psi, phi, e1, e2, orient = _polar(sheet, apex, a, b)
    if not 0 < phi < 2 * np.pi - 1e-9:
        raise ShapingError(f"cone: the angle at {name} between constraint points {a} and "
                           f"{b} is {np.degrees(phi):.4g} degrees; it must be in (0, 360)")
    if min(dist[a], dist[b]) <= 1e-12 * sheet.size:
        raise ShapingError(f"cone: the {name} is at a constraint point")
    c = float(dist[a])
    s_area = c * c * phi / 2
    r = s_area / (np.pi * c)
    h = float(np.sqrt(max(c * c - r * r, 0.0)))
    info = {"shape": "cone", "variant": variant, "side": side,
            "apex": int(vertex) if vertex is not None else [float(v) for v in q],
            "slant": c, "angle": phi, "area": s_area, "radius": r, "height": h,
            "requested_distance": float(distance)}
    rays = psi if region is None else psi[np.asarray(region, bool)]

    def build(zsign):
        if variant == "exact":
            knots = np.unique(np.r_[0.0, np.clip(rays, 0.0, phi), phi])
            sb, spread = exact_pyramid(knots, c, float(dist[b]), distance)
            cb = np.sqrt(max(1 - sb * sb, 0.0))
            # between knots interpolate; beyond A's or B's ray continue at the smooth rate
            az = np.interp(psi, knots, spread) + (np.minimum(psi, 0.0) +
                                                   np.maximum(psi - phi, 0.0)) / sb
            local = np.stack([dist * sb * np.cos(az), dist * sb * np.sin(az),
                              -zsign * dist * cb], 1)
            extra = {"sin_beta": sb, "cone_radius": c * sb, "cone_height": c * cb}
        else:
            theta = psi - phi / 2
            theta_r, theta_b = np.pi - phi / 2, phi / 2
            sep = 2 * np.pi - 2 * np.arcsin(min(distance / (2 * r), 1.0)) if r > 0 else phi
            s_f = float(np.clip((sep - phi) / (2 * theta_r), 0.0, 1.0)) if theta_r > 0 else 0.0
            az = theta * (1 + s_f * theta_r / theta_b) + phi / 2
            rad = (r / c) * dist
            local = np.stack([rad * np.cos(az), rad * np.sin(az),
                              zsign * (h - (h / c) * dist)], 1)
            extra = {"S_f": s_f, "cone_radius": r, "cone_height": h}
        return _to_pattern(local, q, e1, e2, orient), extra

    shape, extra = build(1.0)
    axis = np.array([0.0, 0.0, 1.0])
    want = 1.0 if side == "out" else -1.0
    if _side_sign(sheet, shape, np.r_[q, 0.0], axis, region) * want < 0:
        shape, extra = build(-1.0)
    info.update(extra)
    info["chord"] = float(np.linalg.norm(shape[b] - shape[a]))
    return shape, info


# ---------------------------------------------------------------------------- operation


def cone(sheet: SheetModel, positions: np.ndarray, a: int, b: int,
         distance: float | None = None, targets: np.ndarray | None = None,
         apex=None, variant: str = "exact", side: str = "out",
         correction_iterations: int = 50, reference: np.ndarray | None = None,
         region=None) -> Shaping:
    """Close the sheet into a cone so that constraint points A and B end at ``distance``.

    Args are those of ``cylinder`` plus ``apex`` (a vertex id, or a pattern point (2,)
    off the mesh's vertices: a frustum's apex; default ``find_apex``) and ``region``
    (vertex ids, or (N,) bool; default the whole sheet).
    ``reference`` (default ``positions``) is the state the placement's spin is fitted to.
    A flat state is replaced by the cone, placed so that A and B sit on the targets.
    A bent state (several cones, paper 4.3) gets the cone's moves estimated on the
    flat pattern -- the exact development, which plays the role of the paper's
    temporary flat model -- only inside the apex's influence range, through each
    vertex's tangent frame and normal, then the mass-spring correction (eq. 9) there.
    With a ``region`` only its vertices move (``region_cone``).
    """
    positions = np.asarray(positions, np.float64)
    point = apex is not None and np.ndim(apex) > 0
    if apex is None:
        apex, report = find_apex(sheet, a, b)
    elif point:
        report = {"rule": "given point"}
    else:
        apex = int(apex)
        report = {"rule": "given", **apex_check(sheet, apex, a, b)}
    if region is not None:
        return region_cone(sheet, positions, a, b, apex, region, distance, targets,
                           variant, side, report)
    given = targets is not None
    targets, distance = resolve_targets(positions, sheet.rest, a, b, distance, targets)
    shape, info = cone_map(sheet, a, b, apex, float(distance), variant, side)
    info["apex_search"] = {k: v for k, v in report.items() if k not in ("path_a", "path_b")}
    if point and not is_flat(sheet, positions, piece=sheet.piece[a]):
        raise ShapingError("cone: an apex point needs a flat sheet (its influence range is "
                           "that of a vertex); give a vertex or limit the cone to a region")
    if is_flat(sheet, positions, piece=sheet.piece[a]):
        info["mode"] = "placed"
        ref = positions if reference is None else reference
        return Shaping(place(shape, a, b, targets[0], targets[1], ref), targets, info)
    res = add_cone(sheet, positions, shape, int(apex), targets, info, correction_iterations)
    if not given:  # A and B moved with the sheet: the distance is about where they are now
        res.targets = pair_targets(res.positions, sheet.rest, a, b, float(distance))
    return res


def region_mask(sheet: SheetModel, region) -> np.ndarray:
    """(N,) bool from vertex ids or a mask; raises ShapingError on a bad one."""
    r = np.asarray(region)
    n = sheet.n_vertices
    if r.dtype == bool:
        if r.shape != (n,):
            raise ShapingError(f"cone: a region mask needs {n} entries, got {r.shape}")
        return r.copy()
    ids = r.astype(np.int64).ravel()
    if ids.size and (ids.min() < 0 or ids.max() >= n):
        raise ShapingError(f"cone: region vertex {int(ids[(ids < 0) | (ids >= n)][0])} is "
                           f"not in 0..{n - 1}")
    mask = np.zeros(n, bool)
    mask[ids] = True
    return mask


def ring_region(sheet: SheetModel, vertex: int, rings: int) -> np.ndarray:
    """(N,) bool: the vertices at most ``rings`` edges from ``vertex`` (1: the faces
    around it)."""
    mask = np.zeros(sheet.n_vertices, bool)
    mask[int(vertex)] = True
    e = np.asarray(sheet.edges, np.int64)
    for _ in range(int(rings)):
        hit = mask[e[:, 0]] | mask[e[:, 1]]
        count = mask.sum()
        mask[e[hit].ravel()] = True
        if mask.sum() == count:  # the vertex's whole piece: more rings add nothing
            break
    return mask


def region_cone(sheet: SheetModel, positions: np.ndarray, a: int, b: int, apex, region,
                distance: float | None, targets, variant: str, side: str,
                report: dict) -> Shaping:
    """A cone limited to ``region``: its vertices take the cone map (the exact map's
    rays are the region's own), moved by the rigid motion that best fits the region's
    border (its vertices with an edge to the rest of the sheet; the whole region when
    it has no border or fewer than 3 such vertices) onto where they are now; every
    vertex outside the region keeps its position bit for bit.  A and B end ``distance``
    apart (default: from ``targets``, else 0), where the cone puts them; the solver
    then reconciles the region with the rest of the sheet.  A local closure (the faces
    around one net vertex) so does not bend the whole sheet."""
    mask = region_mask(sheet, region)
    for name, v in (("A", a), ("B", b)):
        if not mask[v]:
            raise ShapingError(f"cone: constraint point {name} (vertex {v}) is outside the "
                               f"region ({int(mask.sum())} vertices); widen the region")
    if distance is None:
        distance = 0.0 if targets is None else \
            float(np.linalg.norm(np.subtract(targets[1], targets[0])))
    shape, info = cone_map(sheet, a, b, apex, float(distance), variant, side, region=mask)
    e = np.asarray(sheet.edges, np.int64)
    cross = mask[e[:, 0]] != mask[e[:, 1]]
    border = np.zeros_like(mask)
    border[e[cross].ravel()] = True
    border &= mask
    fit = border if border.sum() >= 3 else mask
    new = positions.copy()
    new[mask] = rigid_align(shape[fit], positions[fit], shape[mask])
    info.update(mode="region", region=int(mask.sum()),
                apex_search={k: v for k, v in report.items() if k not in ("path_a", "path_b")})
    return Shaping(new, np.stack([new[a], new[b]]), info)


def several_cones(sheet: SheetModel, positions: np.ndarray, joins, variant: str = "exact",
                  side: str = "out") -> tuple[np.ndarray, list[dict]]:
    """Apply cones one after another: ``joins`` is a list of (a, b, distance, apex|None).

    The first one on a flat state is placed exactly; the next ones are added (see
    ``multicone.add_cone``).  Returns (positions (N, 3), the info dict of each cone).
    """
    x = np.asarray(positions, np.float64).copy()
    infos = []
    for a, b, distance, apex in joins:
        res = cone(sheet, x, a, b, distance=distance, apex=apex, variant=variant, side=side)
        x = res.positions
        infos.append(res.info)
    return x, infos


__all__ = ["apex_angle", "apex_check", "apex_point", "cone", "cone_map", "find_apex",
           "paper_apex", "region_cone", "region_mask", "ring_region", "several_cones"]

"""Cylinder processing (paper 4.1): roll the sheet about an axis perpendicular to A->B.

Local frame: A at s = 0, B at s = L (= |B - A| in the pattern) along u = (B - A) / L,
t along v = u turned +90 degrees.  Vertices with s in [0, L] roll about axes parallel
to v; outside that range the sheet moves rigidly with the nearest end.

Variants:
* ``paper``: eq. 5 as written -- walking the vertices in order of s, the exterior angle
  between consecutive ones is proportional to their s spacing, a total turn of
  2 pi (1 - d / L) (a full turn when A and B meet, a half turn at half distance).
  The result is a polygon chain; its chord is not exactly d except at d = 0 and L.
* ``exact``: the isometric roll -- a circular arc of length L whose chord is d, turning
  angle T with d = 2 (L / T) sin(T / 2) (``exact_turn``).  On a mesh we use its
  discrete form (``exact_circle``): the distinct s values of the vertices lie on one
  circle with straight distances equal to their spacings, so a grid whose columns are
  rulings keeps every edge length exactly; the circle's radius tends to L / T as the
  mesh is refined.

Non-rotating regions (paper Fig. 7): a vertex in [0, L] whose straight segment to its
foot on the A-B line (the paper's search along local -y) leaves the sheet is cut off
from the strip; each connected group of such vertices moves rigidly with the roll at
the ruling where it hangs from the rolled region (the median s of the rolled vertices
next to it).  This gives the result of the paper's 0->1 then 1->0 passes.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from paperpbd.shaping.common import (
    GEOMETRY_TOLERANCE,
    SIDES,
    VARIANTS,
    Shaping,
    check_choice,
    check_pair,
    components,
    is_flat,
    lift,
    outer_ring,
    pair_targets,
    place,
    resolve_targets,
    rigid_fit_residual,
    segments_cross,
    spring_correction,
    transfer_moves,
)
from paperpbd.sheet import SheetModel


def exact_turn(length: float, chord: float) -> float:
    """Turning angle T in [0, 2 pi] of an arc of length ``length`` with chord ``chord``
    (d = 2 (L / T) sin(T / 2)); chords outside [0, L] are clamped."""
    ratio = min(max(chord / length, 0.0), 1.0)
    if ratio >= 1.0 - 1e-15:
        return 0.0
    if ratio <= 0.0:
        return 2.0 * np.pi
    return float(brentq(lambda t: np.sinc(t / (2 * np.pi)) - ratio, 1e-12, 2 * np.pi,
                        xtol=1e-15, rtol=1e-15))


def paper_turn(length: float, chord: float) -> float:
    """The paper's total turn 2 pi (1 - d / L), d clamped to [0, L]."""
    return 2.0 * np.pi * (1.0 - min(max(chord / length, 0.0), 1.0))


def nonrotating(sheet: SheetModel, a: int, b: int) -> np.ndarray:
    """(N,) bool: vertices in the A-B strip cut off from the A-B line by the boundary."""
    rest = sheet.rest
    length = check_pair(sheet, a, b)
    u = (rest[b] - rest[a]) / length
    s = (rest - rest[a]) @ u
    tol = GEOMETRY_TOLERANCE * sheet.size
    cand = np.flatnonzero((s >= -tol) & (s <= length + tol))
    foot = rest[a] + np.outer(s[cand], u)
    out = np.zeros(sheet.n_vertices, bool)
    out[cand] = segments_cross(sheet, rest[cand], foot, p_vertex=cand)
    return out


def _ruling_refs(sheet: SheetModel, s: np.ndarray, length: float,
                 cut: np.ndarray) -> np.ndarray:
    """s of the ruling each vertex moves rigidly with: itself (clamped to [0, L]) when
    it rolls, the ruling its non-rotating region hangs from otherwise."""
    ref = np.clip(s, 0.0, length)
    n_groups, label = components(sheet, cut)
    for g in range(n_groups):
        members = np.flatnonzero(label == g)
        touching = outer_ring(sheet, members, cut)
        if touching.size:
            vals = np.sort(ref[touching])
            ref[members] = vals[(vals.size - 1) // 2]  # lower median: a real ruling
        else:  # a separate piece: it stays with its own mean ruling
            ref[members] = float(np.clip(s[members].mean(), 0.0, length))
    return ref


def exact_circle(knots: np.ndarray, chord: float) -> tuple[float, np.ndarray]:
    """The discrete isometric roll: knots (sorted s values, 0 .. L) on one circle with
    the straight distance between consecutive knots equal to their spacing, and the
    chord from the first to the last knot equal to ``chord``.

    Returns (radius, central angle of every knot from the first); radius inf = flat.
    The rulings through the knots then carry the flat strips between them unchanged,
    so a pattern whose edges join consecutive rulings keeps every edge length.
    """
    ds = np.diff(knots)
    ds = ds[ds > 0]
    length = float(ds.sum())
    chord = min(max(chord, 0.0), length)
    if chord >= length * (1 - 1e-13) or ds.size == 0:
        return float("inf"), np.zeros_like(knots)

    def total(rho):
        return float(np.sum(2 * np.arcsin(np.minimum(ds / (2 * rho), 1.0))))

    lo = float(ds.max()) / 2
    if total(lo) < 2 * np.pi:  # a few long spacings: the smallest circle
        rho0 = lo
    else:
        rho0 = brentq(lambda r: total(r) - 2 * np.pi, lo, 1e6 * length, xtol=1e-15 * length,
                      rtol=1e-15)
    if chord <= 0.0:
        rho = rho0
    else:
        def gap(r):
            return 2 * r * np.sin(min(total(r), 2 * np.pi) / 2) - chord
        hi = rho0 * 2
        while gap(hi) < 0:
            hi *= 2
        rho = brentq(gap, rho0, hi, xtol=1e-15 * length, rtol=1e-15)
    ang = np.r_[0.0, np.cumsum(2 * np.arcsin(np.minimum(np.diff(knots) / (2 * rho), 1.0)))]
    return float(rho), ang


def _exact_curve(radius: float, knots: np.ndarray, angles: np.ndarray, sign: float,
                 at: np.ndarray):
    """Point (along, normal) and tangent angle on the discrete roll at s values ``at``
    (knots or between them; the angle is interpolated)."""
    if not np.isfinite(radius):
        return at.copy(), np.zeros_like(at), np.zeros_like(at)
    th = np.interp(at, knots, angles)
    return radius * np.sin(th), -sign * radius * (1.0 - np.cos(th)), th


def _paper_curve(length: float, turn: float, sign: float, knots: np.ndarray, at: np.ndarray):
    """The paper's chain: a segment between consecutive knots is turned by the angle at
    its far end, c * s_{n+1} with c = turn / L (eq. 5 accumulated)."""
    c = turn / length
    ds = np.diff(knots)
    ang = c * knots[1:]
    along = np.r_[0.0, np.cumsum(ds * np.cos(ang))]
    normal = np.r_[0.0, np.cumsum(-sign * ds * np.sin(ang))]
    k = np.clip(np.searchsorted(knots, at, side="right") - 1, 0, len(knots) - 1)
    rem = at - knots[k]
    nxt = np.minimum(k + 1, len(knots) - 1)
    a_next = c * knots[nxt]
    return (along[k] + rem * np.cos(a_next), normal[k] - sign * rem * np.sin(a_next), c * at)


def _roll(sheet: SheetModel, a: int, b: int, distance: float, variant: str, side: str):
    """roll_map, plus the rigid motion (rot, origin) of the part beyond B:
    X -> origin + rot (X - X_b)."""
    check_choice(variant, VARIANTS, "cylinder variant")
    check_choice(side, SIDES, "cylinder side")
    rest = sheet.rest
    length = check_pair(sheet, a, b)
    u = (rest[b] - rest[a]) / length
    v = np.array([-u[1], u[0]])
    rel = rest - rest[a]
    s, t = rel @ u, rel @ v
    cut = nonrotating(sheet, a, b)
    ref = _ruling_refs(sheet, s, length, cut)
    sign = 1.0 if side == "out" else -1.0
    knots = np.unique(np.r_[0.0, np.clip(s, 0.0, length), length])
    if variant == "exact":
        radius, angles = exact_circle(knots, distance)
        turn = float(angles[-1])

        def curve(at):
            return _exact_curve(radius, knots, angles, sign, at)
    else:
        turn = paper_turn(length, distance)

        def curve(at):
            return _paper_curve(length, turn, sign, knots, at)
    along, normal, th = curve(ref)
    off = s - ref  # rigid continuation from the reference ruling
    along = along + off * np.cos(th)
    normal = normal - sign * off * np.sin(th)
    shape = np.empty((sheet.n_vertices, 3))
    shape[:, :2] = rest[a] + np.outer(along, u) + np.outer(t, v)
    shape[:, 2] = normal
    # the rigid motion of the part beyond B: X -> origin + rot (X - X_b)
    end_along, end_normal, end_th = (float(c[0]) for c in curve(np.array([length])))
    tangent = np.r_[np.cos(end_th) * u, -sign * np.sin(end_th)]
    v3 = np.r_[v, 0.0]
    rot = np.column_stack([tangent, v3, np.cross(tangent, v3)]) @ \
        np.column_stack([np.r_[u, 0.0], v3, [0.0, 0.0, 1.0]]).T
    origin = np.r_[rest[a] + end_along * u, end_normal]
    info = {"shape": "cylinder", "variant": variant, "side": side, "turn": float(turn),
            "radius": float(radius if variant == "exact" else
                            (length / turn if turn > 0 else np.inf)),
            "rest_distance": length, "requested_distance": float(distance),
            "chord": float(np.linalg.norm(shape[b] - shape[a])),
            "non_rotating": int(cut.sum())}
    return shape, info, (rot, origin)


def roll_map(sheet: SheetModel, a: int, b: int, distance: float, variant: str = "exact",
             side: str = "out") -> tuple[np.ndarray, dict]:
    """The rolled sheet as a flat map (N, 3) in the pattern frame (A stays put, the part
    before A does not move) and a dict of what was computed.

    ``side`` 'out' rolls with the printed side (+z) outside the cylinder, 'in' inside.
    """
    shape, info, _ = _roll(sheet, a, b, distance, variant, side)
    return shape, info


def cylinder(sheet: SheetModel, positions: np.ndarray, a: int, b: int,
             distance: float | None = None, targets: np.ndarray | None = None,
             variant: str = "exact", side: str = "out", correction_iterations: int = 50,
             reference: np.ndarray | None = None) -> Shaping:
    """Roll the sheet so that constraint points A and B end at ``distance``.

    Args:
        sheet: the sheet model.
        positions: (N, 3) float64 current state (not modified).
        a, b: vertex ids of the constraint points.
        distance: requested A-B distance; default |targets[1] - targets[0]|.
        targets: (2, 3) where A and B should go; default: at ``distance`` about their
            current midpoint, along their current direction.
        variant: 'exact' (isometric arc) or 'paper' (eq. 5).
        side: 'out' (printed side outside) or 'in'.
        reference: the state the placement's spin is fitted to (default ``positions``;
            a drag passes the previous frame so that the roll does not flip).

    A flat state is replaced by the roll, placed so that A and B sit on the targets
    (exactly for the exact variant).  A state that is already bent (a repeated
    cylinder) gets the roll's moves, estimated on the flat pattern, through each
    vertex's tangent frame and normal, anchored on the side that is bent more, and
    then the mass-spring correction (eq. 9).
    """
    positions = np.asarray(positions, np.float64)
    given = targets is not None
    targets, distance = resolve_targets(positions, sheet.rest, a, b, distance, targets)
    shape, info, (rot, origin) = _roll(sheet, a, b, float(distance), variant, side)
    if is_flat(sheet, positions, piece=sheet.piece[a]):
        info["mode"] = "placed"
        ref = positions if reference is None else reference
        return Shaping(place(shape, a, b, targets[0], targets[1], ref), targets, info)
    info["mode"] = "composed"
    flat = lift(sheet.rest)
    length = info["rest_distance"]
    u = (sheet.rest[b] - sheet.rest[a]) / length
    s = (sheet.rest - sheet.rest[a]) @ u
    before, after = s < 0, s > length
    if rigid_fit_residual(flat[after], positions[after]) > \
            rigid_fit_residual(flat[before], positions[before]):
        # the B side is bent more: keep it where it is and move the A side instead
        shape = (shape - origin) @ rot + flat[b]
        info["anchor"] = "b"
    else:
        info["anchor"] = "a"
    new = transfer_moves(sheet, positions, shape - flat, np.ones(sheet.n_vertices, bool))
    info["correction_strain"] = spring_correction(sheet, new, np.ones(sheet.n_vertices, bool),
                                                  correction_iterations)
    if not given:  # A and B moved with the sheet: the distance is about where they are now
        targets = pair_targets(new, sheet.rest, a, b, float(distance))
    return Shaping(new, targets, info)

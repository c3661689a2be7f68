"""What the cylinder and cone shapings share: frames, placement, visibility, move transfer.

Conventions: a *flat map* is an (N, 3) float64 array Y giving every vertex's shaped
position in the *pattern frame* -- the flat sheet at z = 0 with its printed side
towards +z (pattern triangles are counter-clockwise, so their normals point to +z).
A shaping turns a flat map into positions either by placing it rigidly (when the
current state is still flat) or by transferring its moves onto a bent state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from paperpbd.core.geometry import axis_angle, rigid_align, rigid_fit, rotation_between
from paperpbd.errors import PaperpbdError
from paperpbd.shaping import kernels
from paperpbd.sheet import SheetModel

#: a state whose distance to the rigidly placed flat pattern stays below this fraction
#: of the sheet size counts as flat (the solver's buckling bump is 1e-4)
FLAT_TOLERANCE = 1e-3
#: points closer than this fraction of the sheet size to a line count as on it.  Pattern
#: files round their coordinates: a 20 x 5 cm strip turned by 0.3 rad and written with
#: 6 decimals (in metres) has its edge vertices up to 5e-6 of its size off their lines.
#: At 1e-9 the vertices of the edge a roll runs along were each off the sheet by their
#: rounding, 203 of its 451 vertices counted as cut off from the roll (``nonrotating``)
#: and the exact roll came out strained 5e-2 (8.7 turned by 1.1 rad); now 0 and 3e-7
GEOMETRY_TOLERANCE = 1e-5

VARIANTS = ("exact", "paper")
SIDES = ("out", "in")


class ShapingError(PaperpbdError):
    """A shaping operation cannot be applied (coincident points, no cone apex, ...)."""


@dataclass
class Shaping:
    """The outcome of a shaping call.

    Attributes:
        positions: (N, 3) float64 new positions (the solver's initial state).
        targets: (2, 3) float64 where constraint points A and B should be held.
        info: what was chosen and measured (variant, turn angle, cone radius, apex, ...).
    """

    positions: np.ndarray
    targets: np.ndarray
    info: dict = field(default_factory=dict)


def check_choice(value: str, choices: tuple, what: str) -> str:
    if value not in choices:
        raise ShapingError(f"{what} '{value}' is not one of {', '.join(choices)}")
    return value


def check_pair(sheet: SheetModel, a: int, b: int) -> float:
    """Rest distance of constraint points A and B (an error if they coincide)."""
    n = sheet.n_vertices
    for name, v in (("a", a), ("b", b)):
        if not 0 <= int(v) < n:
            raise ShapingError(f"constraint point {name} = {v} is out of range 0..{n - 1}")
    length = float(np.linalg.norm(sheet.rest[b] - sheet.rest[a]))
    if length <= GEOMETRY_TOLERANCE * sheet.size:
        raise ShapingError(f"constraint points {a} and {b} are at the same pattern point")
    return length


def lift(rest: np.ndarray) -> np.ndarray:
    """(N, 3) pattern frame positions of the flat sheet."""
    return np.column_stack([rest, np.zeros(rest.shape[0])])


def is_flat(sheet: SheetModel, positions: np.ndarray, tolerance: float = FLAT_TOLERANCE,
            piece: int | None = None) -> bool:
    """Whether positions are the flat pattern moved rigidly (up to tolerance * size),
    each piece on its own (a scene places pieces apart), or only ``piece``."""
    positions = np.asarray(positions, np.float64)
    pieces = range(sheet.n_pieces) if piece is None else (int(piece),)
    for k in pieces:
        v = np.flatnonzero(sheet.piece == k) if sheet.n_pieces > 1 else slice(None)
        flat = rigid_align(lift(sheet.rest[v]), positions[v])
        if not float(np.linalg.norm(flat - positions[v], axis=1).max()) < \
                tolerance * sheet.size:
            return False
    return True


def keep_other_pieces(sheet: SheetModel, before: np.ndarray, after: np.ndarray,
                      piece: int) -> np.ndarray:
    """``after`` (N, 3) with every vertex outside ``piece`` back at ``before``: a
    shaping maps the whole pattern, but shaping one piece never moves another."""
    if sheet.n_pieces > 1:
        other = sheet.piece != piece
        after = np.array(after, np.float64)
        after[other] = np.asarray(before, np.float64)[other]
    return after


def resolve_targets(positions: np.ndarray, rest: np.ndarray, a: int, b: int,
                    distance: float | None, targets) -> tuple[np.ndarray, float]:
    """(2, 3) targets of A and B and their distance, from whichever of the two is given
    (``targets`` wins; with only ``distance``, ``pair_targets``)."""
    if targets is None:
        if distance is None:
            raise ValueError("give distance or targets")
        targets = pair_targets(positions, rest, a, b, float(distance))
    targets = np.asarray(targets, np.float64).reshape(2, 3)
    if distance is None:
        distance = float(np.linalg.norm(targets[1] - targets[0]))
    return targets, float(distance)


def pair_targets(positions: np.ndarray, rest: np.ndarray, a: int, b: int,
                 distance: float) -> np.ndarray:
    """(2, 3) targets for A and B at ``distance``, about their current midpoint and
    along their current direction (along the pattern's when they coincide)."""
    pa, pb = positions[a], positions[b]
    mid = 0.5 * (pa + pb)
    d = pb - pa
    norm = np.linalg.norm(d)
    if norm <= 1e-12 * max(1.0, np.abs(positions).max()):
        d = np.r_[rest[b] - rest[a], 0.0]
        norm = np.linalg.norm(d)
    u = d / norm
    return np.stack([mid - 0.5 * distance * u, mid + 0.5 * distance * u])


def place(shape: np.ndarray, a: int, b: int, pa: np.ndarray, pb: np.ndarray,
          reference: np.ndarray) -> np.ndarray:
    """Move ``shape`` (N, 3) rigidly so that A, B sit on the targets pa, pb.

    The midpoint of A and B goes to the targets' midpoint and the direction A->B to
    pa->pb; the remaining spin about that axis best fits ``reference`` (the current
    positions), so that a shaping repeated frame by frame does not flip.  When A and B
    coincide (a closed shape) A goes to pa and the full rotation is fitted.
    """
    ya, yb = shape[a], shape[b]
    mid_y, mid_t = 0.5 * (ya + yb), 0.5 * (pa + pb)
    cy, ct = yb - ya, pb - pa
    ny, nt = np.linalg.norm(cy), np.linalg.norm(ct)
    scale = max(1.0, float(np.abs(shape).max()))
    src = shape - mid_y
    dst = reference - reference.mean(0)
    if ny < 1e-9 * scale or nt < 1e-9 * scale:
        # closed shape (or target): fit the full rotation about A's spot
        rot, _ = rigid_fit(src, dst)
        return src @ rot.T + mid_t
    axis = ct / nt
    r0 = rotation_between(cy / ny, axis)
    s1 = src @ r0.T
    # spin about the axis: maximise sum b . R(phi) a over the parts perpendicular to it
    s1c = s1 - s1.mean(0)
    a_perp = s1c - np.outer(s1c @ axis, axis)
    b_perp = dst - np.outer(dst @ axis, axis)
    cos_term = float((a_perp * b_perp).sum())
    sin_term = float((np.cross(axis, a_perp) * b_perp).sum())
    phi = np.arctan2(sin_term, cos_term) if abs(sin_term) + abs(cos_term) > 0 else 0.0
    return s1 @ axis_angle(axis, phi).T + mid_t


def boundary_corners(sheet: SheetModel) -> np.ndarray:
    """(K, 3) int64 (prev, v, next) of every boundary vertex, in boundary order."""
    rows = []
    for loop in sheet.boundary_loops:
        loop = np.asarray(loop, np.int64)
        rows.append(np.stack([np.roll(loop, 1), loop, np.roll(loop, -1)], 1))
    if not rows:
        return np.zeros((0, 3), np.int64)
    return np.ascontiguousarray(np.concatenate(rows), dtype=np.int64)


def segments_cross(sheet: SheetModel, p: np.ndarray, q: np.ndarray,
                   p_vertex=None, q_vertex=None) -> np.ndarray:
    """(S,) bool: which pattern segments p[s] -> q[s] leave the sheet (see kernels).

    p_vertex, q_vertex: (S,) int vertex ids of the ends where they are vertices (-1 or
    None where not), so that a split vertex's other copies do not count at that end.
    """
    q = np.ascontiguousarray(q, dtype=np.float64).reshape(-1, 2)
    p = np.ascontiguousarray(np.broadcast_to(p, q.shape), dtype=np.float64)
    n = p.shape[0]

    def ids(v):
        if v is None:
            return -np.ones(n, np.int64)
        return np.ascontiguousarray(np.broadcast_to(np.asarray(v, np.int64), (n,)))

    out = np.zeros(n, dtype=np.bool_)
    kernels.segments_cross_boundary(p, q, ids(p_vertex), ids(q_vertex),
                                    np.ascontiguousarray(sheet.rest, dtype=np.float64),
                                    boundary_corners(sheet),
                                    GEOMETRY_TOLERANCE * sheet.size, out)
    return out


def influence_range(sheet: SheetModel, apex: int) -> np.ndarray:
    """(N,) bool: vertices whose straight segment to the apex, in the pattern, stays in
    the sheet (paper 4.3.3).  The apex itself is in its range."""
    rest = sheet.rest
    inside = ~segments_cross(sheet, np.broadcast_to(rest[apex], rest.shape), rest,
                             p_vertex=apex, q_vertex=np.arange(sheet.n_vertices))
    inside[apex] = True
    return inside


def components(sheet: SheetModel, mask: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of the mesh restricted to ``mask`` vertices.

    Returns (count, label) with label (N,) int64, -1 outside the mask."""
    e = sheet.edges
    keep = mask[e[:, 0]] & mask[e[:, 1]]
    n = sheet.n_vertices
    ek = e[keep]
    g = coo_matrix((np.ones(len(ek)), (ek[:, 0], ek[:, 1])), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    label = -np.ones(n, np.int64)
    uniq, inv = np.unique(lab[mask], return_inverse=True)
    label[mask] = inv.ravel()
    return len(uniq), label


def vertex_frames(sheet: SheetModel, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-vertex tangent frames of a deformed state.

    Returns (J, n): J (N, 3, 2) float64 maps a pattern vector at the vertex to the
    deformed state (area-weighted mean of its triangles' deformation gradients, made
    orthonormal), n (N, 3) float64 the unit normal on the printed side (J e1 x J e2).
    """
    t = sheet.triangles
    r, x = sheet.rest, positions
    dr = np.stack([r[t[:, 1]] - r[t[:, 0]], r[t[:, 2]] - r[t[:, 0]]], axis=2)  # (M,2,2)
    dx = np.stack([x[t[:, 1]] - x[t[:, 0]], x[t[:, 2]] - x[t[:, 0]]], axis=2)  # (M,3,2)
    grad = dx @ np.linalg.inv(dr)  # (M,3,2)
    area = 0.5 * np.abs(dr[:, 0, 0] * dr[:, 1, 1] - dr[:, 0, 1] * dr[:, 1, 0])
    acc = np.zeros((sheet.n_vertices, 3, 2))
    for k in range(3):
        np.add.at(acc, t[:, k], grad * area[:, None, None])
    u, _, vt = np.linalg.svd(acc, full_matrices=False)  # polar part: closest orthonormal
    frame = u @ vt
    normal = np.cross(frame[:, :, 0], frame[:, :, 1])
    return frame, normal


def transfer_moves(sheet: SheetModel, base: np.ndarray, moves: np.ndarray,
                   mask: np.ndarray, source: np.ndarray | None = None) -> np.ndarray:
    """Add the moves (N, 3) of a shaped sheet to another state, vertex by vertex.

    A move is read in the tangent frame and normal of the vertex in ``source`` (the
    state the moves start from; default the flat pattern, whose frame is the pattern
    axes and +z) and applied in the frame of the vertex in ``base``: the in-plane part
    through its tangent frame, the out-of-plane part along its printed-side normal
    (paper 4.3.1).  Only ``mask`` vertices move.  When ``base`` is ``source`` moved
    rigidly this is exactly the shaped sheet moved the same way.
    """
    frame, normal = vertex_frames(sheet, base)
    to_base = np.concatenate([frame, normal[:, :, None]], axis=2)  # (N, 3, 3)
    if source is None:
        local = moves
    else:
        sf, sn = vertex_frames(sheet, source)
        from_src = np.concatenate([sf, sn[:, :, None]], axis=2)
        local = np.einsum("nji,nj->ni", from_src, moves)
    out = base.copy()
    out[mask] += np.einsum("nij,nj->ni", to_base[mask], local[mask])
    return out


def spring_correction(sheet: SheetModel, positions: np.ndarray, movable: np.ndarray,
                      iterations: int = 50, stiffness: float = 1.0) -> float:
    """Paper eq. 9 over the mesh edges, in place on the ``movable`` (N,) bool vertices
    of ``positions`` (N, 3); returns the last sweep's max |d| / rest.

    Bend links are left out: a bend link only pushes where the sheet bends, so eq. 9
    over them would undo the very bending the shaping made (a rolled tube un-rolled to
    strain 7e-3 at full weight); the solver weighs them by bend_stiffness against the
    stretch penalty, about 1e-8, which is nothing at this scale."""
    n = sheet.n_vertices
    return float(kernels.correct_springs(positions, sheet.edges, sheet.edge_rest_length,
                                         np.ascontiguousarray(movable, dtype=np.bool_),
                                         float(stiffness), int(iterations),
                                         np.zeros((n, 3)), np.zeros(n)))


def rigid_fit_residual(rest3: np.ndarray, x: np.ndarray) -> float:
    """RMS distance between x and the rigidly best-fitted rest3 (0 for < 3 points)."""
    if x.shape[0] < 3:
        return 0.0
    return float(np.sqrt(np.mean(np.sum((rigid_align(rest3, x) - x) ** 2, axis=1))))


def outer_ring(sheet, members: np.ndarray, excluded: np.ndarray) -> np.ndarray:
    """(K,) int64 vertices adjacent to ``members`` that are not ``excluded`` (N,) bool:
    where a cut-off or hidden group hangs from the rest of the sheet."""
    ptr, nbr = sheet.neighbors_ptr, sheet.neighbors
    ring = np.unique(np.concatenate([nbr[ptr[v]:ptr[v + 1]] for v in members]))
    return ring[~excluded[ring]]

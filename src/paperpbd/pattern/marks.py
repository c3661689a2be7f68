"""What a pattern marks beyond its triangles: crease lines and glue seams.

These are plain data delivered by the readers (SVG, FOLD, unfold); the sheet model
turns them into constraints.  Every array is read-only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from paperpbd.core.arrays import frozen

#: crease assignments: mountain, valley, unassigned (folds either way, to |angle|),
#: free (no target and no resistance: the paper turns freely about it)
CREASE_ASSIGNMENTS = ("M", "V", "U", "F")




@dataclass(frozen=True, eq=False)
class Creases:
    """Crease lines, one row per mesh edge that lies on a drawn crease line.

    Attributes:
        edges: (C, 2) int64 vertex pairs (i < j), each a mesh edge of the pattern.
        assignment: (C,) <U1, one of CREASE_ASSIGNMENTS.
        angle: (C,) float64 target fold angle in degrees with FOLD's sign convention
            (valley > 0, mountain < 0; 0 flat, +-180 folded flat); for 'U' only its
            magnitude counts; NaN for 'F'.
        line: (C,) int64 index of the drawn crease line each edge belongs to.
        line_names: one name per drawn line (an SVG element id, "FOLD edge 12", ...),
            for messages.
    """

    edges: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    assignment: np.ndarray = field(default_factory=lambda: np.zeros(0, "<U1"))
    angle: np.ndarray = field(default_factory=lambda: np.zeros(0))
    line: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    line_names: tuple[str, ...] = ()

    def __post_init__(self):
        e = np.sort(np.asarray(self.edges, np.int64).reshape(-1, 2), axis=1)
        object.__setattr__(self, "edges", frozen(e, np.int64))
        object.__setattr__(self, "assignment", frozen(self.assignment, "<U1"))
        object.__setattr__(self, "angle", frozen(self.angle, np.float64))
        object.__setattr__(self, "line", frozen(self.line, np.int64))
        n = len(self.edges)
        if not (len(self.assignment) == len(self.angle) == len(self.line) == n):
            raise ValueError("Creases: edges, assignment, angle and line must have one row "
                             "per crease edge")

    def __len__(self) -> int:
        return int(self.edges.shape[0])

    def with_held_flat(self, edges) -> Creases:
        """These creases plus one held at 0 degrees (assignment V, a line each, named
        "flat face edge k") on each of ``edges`` (K, 2): a face kept flat, as card."""
        e = np.asarray(edges, np.int64).reshape(-1, 2)
        k, nl = len(e), len(self.line_names)
        return Creases(np.concatenate([self.edges, e]),
                       np.concatenate([self.assignment, np.full(k, "V")]),
                       np.concatenate([self.angle, np.zeros(k)]),
                       np.concatenate([self.line, nl + np.arange(k)]),
                       (*self.line_names, *(f"flat face edge {i}" for i in range(k))))


@dataclass(frozen=True, eq=False)
class Seam:
    """Two boundary paths that are glued together.

    Attributes:
        a: (n,) int64 vertices of one boundary path, in boundary order.
        b: (m,) int64 vertices of the partner path, ordered so that a[0] meets b[0] and
            a[-1] meets b[-1] (vertex counts may differ: points meet segments).
        label: the name the pattern gives the seam (a printed number, "seam 3").
    """

    a: np.ndarray
    b: np.ndarray
    label: str = ""

    def __post_init__(self):
        object.__setattr__(self, "a", frozen(self.a, np.int64))
        object.__setattr__(self, "b", frozen(self.b, np.int64))

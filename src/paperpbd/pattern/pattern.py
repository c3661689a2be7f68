"""The Pattern: what was loaded or generated, before any simulation."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from paperpbd.core.arrays import frozen
from paperpbd.pattern.marks import Creases, Seam
from paperpbd.pattern.validate import cross2, validate_arrays

#: a scene's `near` point farther than this fraction of the sheet size from every vertex
#: (or crease line) is an error
NEAR_LIMIT = 0.05
#: the length units a pattern may be drawn in (a label kept with its coordinates): the
#: FOLD format's frame_unit values and the SVG ones paperpbd reads
LENGTH_UNITS = ("mm", "cm", "m", "in", "pt", "px", "um", "nm")


@dataclass(frozen=True, eq=False)
class Pattern:
    """A flat papercraft pattern.

    Attributes:
        rest: (N, 2) float64, rest (pattern) coordinates of the vertices.
        triangles: (M, 3) int64, vertex indices, counter-clockwise in the pattern
            plane (the printed side faces +z).
        uv: (N, 2) float64, texture coordinates; rest normalised to the bounding
            box when the source has none.
        texture: path of the printed design image, or None.
        source: where the pattern came from (a path or a generator call), used in messages.
        creases: crease lines (pattern/marks.py); empty when the source has none.
        seams: glue seams the source names (printed glue numbers, FOLD joins, unfold cuts).
        units: unit of the rest coordinates ("mm", "px", ...; "" when the source says none).
        notes: what the reader found in the source and went past (a drawing's elements
            skipped, lines that meet at a small angle), one message each.
    """

    rest: np.ndarray
    triangles: np.ndarray
    uv: np.ndarray
    texture: Path | None = None
    source: str = "<pattern>"
    creases: Creases = field(default_factory=Creases)
    seams: tuple[Seam, ...] = ()
    units: str = ""
    notes: tuple[str, ...] = ()

    @classmethod
    def from_arrays(
        cls,
        rest,
        triangles,
        uv=None,
        texture: str | Path | None = None,
        source: str = "<arrays>",
    ) -> Pattern:
        """Validate raw arrays and build a Pattern (winding made counter-clockwise)."""
        rest, triangles, uv = validate_arrays(rest, triangles, uv, source)
        if uv is None:
            uv = normalised_uv(rest)
        tex = Path(texture) if texture is not None else None
        return cls(frozen(rest), frozen(triangles), frozen(uv), tex, source)

    @property
    def n_vertices(self) -> int:
        return int(self.rest.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def size(self) -> float:
        """Diagonal of the rest bounding box: the length scale of the sheet."""
        return float(np.linalg.norm(self.rest.max(axis=0) - self.rest.min(axis=0)))

    def area(self) -> float:
        a, b, c = (self.rest[self.triangles[:, k]] for k in range(3))
        return float(0.5 * np.abs(cross2(b - a, c - a)).sum())

    def nearest_vertex(self, point) -> tuple[int, float]:
        """Index of the rest vertex nearest to a 2D point, and its distance."""
        d = np.linalg.norm(self.rest - np.asarray(point, dtype=np.float64)[:2], axis=1)
        i = int(np.argmin(d))
        return i, float(d[i])


def normalised_uv(rest: np.ndarray) -> np.ndarray:
    lo = rest.min(axis=0)
    span = rest.max(axis=0) - lo
    span[span == 0] = 1.0
    return (rest - lo) / span

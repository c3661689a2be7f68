"""Built-in pattern generators: the shapes the tests, scenes and benchmarks use.

Grids are laid so that their lines follow the rulings of the exact developable
shapes (lines of constant x for a rectangle rolled about an axis parallel to y,
rays from the apex for a sector), so the exact shapes are reachable with zero strain.
"""

from __future__ import annotations

import math

import numpy as np

from paperpbd.errors import PatternError
from paperpbd.pattern.pattern import Pattern


def _grid_triangles(nx: int, ny: int) -> np.ndarray:
    """Triangles of an (nx+1) x (ny+1) vertex grid, vertex id = j * (nx + 1) + i."""
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    v00 = (j * (nx + 1) + i).ravel()
    v10, v01, v11 = v00 + 1, v00 + nx + 1, v00 + nx + 2
    # alternate the diagonal so that no direction is favoured in the plane
    flip = ((i + j) % 2).ravel().astype(bool)
    t1 = np.where(flip[:, None], np.stack([v00, v10, v01], 1), np.stack([v00, v10, v11], 1))
    t2 = np.where(flip[:, None], np.stack([v10, v11, v01], 1), np.stack([v00, v11, v01], 1))
    return np.concatenate([t1, t2]).astype(np.int64)


#: the most cells a generator makes (its counts' product): the triangulated drawings'
#: limit (triangulate.py MAX_TRIANGLES); nx = ny = 100000 asked numpy for 75 GiB
MAX_CELLS = 2.5e6


def _check_counts(**counts: int) -> None:
    for name, value in counts.items():
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise PatternError(f"generator parameter '{name}' must be a positive integer, "
                               f"got {value!r}")
    cells = math.prod(int(v) for v in counts.values())
    if cells > MAX_CELLS:
        given = ", ".join(f"{k}={v}" for k, v in counts.items())
        raise PatternError(f"generator parameters {given}: {cells:.3g} cells, more than "
                           f"{MAX_CELLS:g}")


def _check_positive(**values: float) -> None:
    for name, value in values.items():
        if not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
            raise PatternError(f"generator parameter '{name}' must be a positive number, "
                               f"got {value!r}")


def rectangle(width: float = 1.0, height: float = 0.25, nx: int = 40, ny: int = 10) -> Pattern:
    """A width x height rectangle with its lower-left corner at the origin, nx x ny cells."""
    _check_positive(width=width, height=height)
    _check_counts(nx=nx, ny=ny)
    x, y = np.meshgrid(np.linspace(0, width, nx + 1), np.linspace(0, height, ny + 1))
    rest = np.stack([x.ravel(), y.ravel()], 1)
    return Pattern.from_arrays(rest, _grid_triangles(nx, ny),
                               source=f"rectangle({width}, {height}, nx={nx}, ny={ny})")


def sector(radius: float = 1.0, angle: float = 120.0, n_radial: int = 12,
           n_angular: int | None = None, inner_radius: float = 0.0) -> Pattern:
    """A disk sector (annulus sector when inner_radius > 0) with its apex at the origin.

    The sector spans polar angles [0, angle] degrees.  Vertices lie on rays from the
    apex (the rulings of the cone the sector closes into) and on concentric arcs.
    """
    _check_positive(radius=radius, angle=angle)
    if not 0 <= inner_radius < radius:
        raise PatternError(f"generator parameter 'inner_radius' must be in [0, radius), "
                           f"got {inner_radius!r}")
    if angle >= 360:
        raise PatternError(f"generator parameter 'angle' must be below 360 degrees, got {angle}")
    if n_angular is None:
        n_angular = max(2, int(round(n_radial * np.radians(angle))))
    _check_counts(n_radial=n_radial, n_angular=n_angular)
    psi = np.radians(angle) * np.arange(n_angular + 1) / n_angular
    na = n_angular + 1
    pts, tris = [], []
    if inner_radius == 0:
        pts.append([0.0, 0.0])
        radii = radius * np.arange(1, n_radial + 1) / n_radial
        first = 1
        for i in range(n_angular):
            tris.append([0, first + i, first + i + 1])
    else:
        radii = np.linspace(inner_radius, radius, n_radial + 1)
        first = 0
    for r in radii:
        pts.extend(np.stack([r * np.cos(psi), r * np.sin(psi)], 1).tolist())
    for j in range(len(radii) - 1):
        for i in range(n_angular):
            a = first + j * na + i
            b, c, d = a + 1, a + na + 1, a + na
            # counter-clockwise: inner ray i, outer ray i, outer ray i+1, inner ray i+1
            if (i + j) % 2:
                tris += [[a, d, c], [a, c, b]]
            else:
                tris += [[a, d, b], [d, c, b]]
    src = (f"sector(radius={radius}, angle={angle}, n_radial={n_radial}, "
           f"n_angular={n_angular}, inner_radius={inner_radius})")
    return Pattern.from_arrays(np.array(pts), np.array(tris), source=src)


def annulus_sector(inner_radius: float = 0.5, radius: float = 1.0, angle: float = 120.0,
                   n_radial: int = 6, n_angular: int | None = None) -> Pattern:
    """An annulus sector: a sector with the part within inner_radius of the apex removed."""
    return sector(radius=radius, angle=angle, n_radial=n_radial, n_angular=n_angular,
                  inner_radius=inner_radius)


def slit_rectangle(width: float = 1.0, height: float = 1.0, nx: int = 24, ny: int = 24,
                   slits=((1 / 3, 0.0, 0.5), (2 / 3, 0.0, 0.5))) -> Pattern:
    """A rectangle with vertical cuts; each slit is (x, y0, y1), snapped to grid lines.

    A slit end on the boundary opens the cut to the outside; an end inside the sheet
    is the slit's tip, which stays joined.
    """
    base = rectangle(width, height, nx, ny)
    rest = base.rest.copy()
    tri = base.triangles.copy()
    hx, hy = width / nx, height / ny
    for k, slit in enumerate(slits):
        try:
            x, y0, y1 = (float(s) for s in slit)
        except (TypeError, ValueError):
            raise PatternError(f"slit {k} must be [x, y0, y1], got {slit!r}") from None
        if not all(math.isfinite(v) for v in (x, y0, y1)):
            raise PatternError(f"slit {k} must be three finite numbers [x, y0, y1], got "
                               f"{slit!r}")
        i = int(round(x / hx))
        j0, j1 = sorted((int(round(y0 / hy)), int(round(y1 / hy))))
        if not 0 < i < nx or j1 == j0 or j0 < 0 or j1 > ny:
            raise PatternError(f"slit {k} ({slit!r}) must lie strictly inside the sheet's "
                               "width and span at least one cell")
        if j0 > 0 and j1 < ny:
            js = range(j0 + 1, j1)  # both tips inside: only the interior vertices split
        else:
            js = range(j0, j1 + 1)
            js = [j for j in js if j in (0, ny) or j0 < j < j1]
        centroid_x = rest[tri].mean(axis=1)[:, 0]
        right = centroid_x > i * hx
        for j in js:
            v = j * (nx + 1) + i
            dup = rest.shape[0]
            rest = np.vstack([rest, rest[v]])
            sel = right[:, None] & (tri == v)
            tri[sel] = dup
    return Pattern.from_arrays(rest, tri, source=f"slit_rectangle({width}, {height}, "
                               f"nx={nx}, ny={ny}, slits={[list(s) for s in slits]})")


GENERATORS = {
    "rectangle": rectangle,
    "sector": sector,
    "annulus_sector": annulus_sector,
    "slit_rectangle": slit_rectangle,
}

"""The shape case: a strip rolled to a closed cylinder, a sector closed to a cone.

    python bench/shape.py [--kind cone] [--size 100k] [--mesh delaunay] [--method auto]
                          [--repeats 3]

runs one of them ``--repeats`` times and prints a markdown table: each run, and the
issue's target for the size where it has one (TARGET_S; bench/docs.py puts the 100k
cone's in docs/benchmarks.md).  The benchmark runs the 1k and 10k ones through
``python -m paperpbd bench``.

Each is shaped by ``paperpbd.shaping.shape_simulator`` (the developable initial
shape, distance 0) and, in the full run, also left unshaped (B's target simply set
onto A), then solved by each paperpbd method with ``Simulator.solve`` to max strain
TOLERANCE (1e-6): the time to tolerance, the final max strain, and the shape error
against the exact surface (after the best rigid motion, either side).  Two meshes:
``grid`` (the generators' lattices, whose lines are the rulings) and ``delaunay``
(jittered points, scipy Delaunay, seeded; what an unfolding tool or an image gives).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench.cases import JITTER, JITTER_SEED, jittered_rectangle  # noqa: E402
from paperpbd import metrics  # noqa: E402
from paperpbd.pattern.generate import rectangle, sector  # noqa: E402
from paperpbd.pattern.pattern import Pattern  # noqa: E402
from paperpbd.shaping import shape_simulator  # noqa: E402
from paperpbd.sheet import SheetModel  # noqa: E402
from paperpbd.simulator import Simulator  # noqa: E402

#: size label -> grid of the cylinder strip (nx, ny) and of the cone sector (n_radial, n_angular)
CYLINDER_GRIDS = {"warmup": (16, 4), "1k": (64, 16), "10k": (200, 50)}
CONE_GRIDS = {"warmup": (6, 10), "1k": (24, 40), "10k": (75, 135)}
CONE_ANGLE = 120.0
#: the Delaunay sector: the issue's 90-degree sector, point spacing per size (about 1.3k,
#: 10k and 98k vertices; 100k is not in the benchmark's runs: ``main`` runs it)
DELAUNAY_CONE_ANGLE = 90.0
DELAUNAY_SPACING = {"warmup": 0.12, "1k": 0.0274, "10k": 0.0098, "100k": 0.0031}
#: radius of the ray-aligned fan of points about the Delaunay sector's apex
APEX_FAN = 0.1
TOLERANCE = 1e-6
#: the issue's time to TOLERANCE for a shaped Delaunay pattern, seconds, by size (the
#: 1k and 10k ones are also bench/report.py's SHAPE_TARGET_S)
TARGET_S = {"1k": 0.1, "10k": 0.5, "100k": 10.0}
#: solve chunks: first max_iterations and growth (a chunk ends at the tolerance)
CHUNK = {"gs": 100, "newton": 5, "hybrid": 20, "auto": 20}
CHUNK_GROWTH = 2.0


def jittered_sector(angle: float, spacing: float, seed: int = JITTER_SEED,
                    jitter: float = JITTER) -> Pattern:
    """A sector of radius 1 and ``angle`` degrees (at most 180: convex), apex at the
    origin, meshed by Delaunay of jittered points about ``spacing`` apart: the apex
    and the two corners fixed, points along the two straight sides and the arc moved
    along them, interior points of a jittered square lattice at least half a spacing
    inside.  Within APEX_FAN of the apex the points lie on rings of one angular
    division (rays, as an unfolder's cone net has them): a Delaunay triangle there
    spanning tens of degrees at the apex would collapse when the sector closes (its
    two far corners meet), and no mesh of a closed cone has one."""
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    phi = math.radians(angle)
    h = spacing

    def along(n):  # n - 1 interior parameters in (0, 1), jittered, ends excluded
        t = np.arange(1, n) / n
        return t + rng.uniform(-jitter, jitter, n - 1) / n

    n_side = max(2, int(round(1.0 / h)))
    n_arc = max(2, int(round(phi / h)))
    t = along(n_side)
    a = phi * along(n_arc)
    pts = [np.zeros((1, 2)), [[1.0, 0.0]], [[math.cos(phi), math.sin(phi)]],
           np.column_stack([t, 0 * t]), np.column_stack([t * math.cos(phi), t * math.sin(phi)]),
           np.column_stack([np.cos(a), np.sin(a)])]
    rings = np.arange(1, max(1, int(APEX_FAN / h)) + 1) * h
    psi = phi * np.arange(1, n_arc) / n_arc
    rr, pp = (v.ravel() for v in np.meshgrid(rings, psi))
    pts.append(np.column_stack([rr * np.cos(pp), rr * np.sin(pp)]))
    t = t[t > rings[-1] + 0.5 * h]  # side points beyond the fan (the fan has its own)
    pts[3] = np.column_stack([np.r_[rings, t], 0 * np.r_[rings, t]])
    pts[4] = np.column_stack([np.r_[rings, t] * math.cos(phi), np.r_[rings, t] * math.sin(phi)])
    g = np.arange(-1.0, 1.0 + h, h)
    x, y = (v.ravel() for v in np.meshgrid(g, g))
    x = x + rng.uniform(-jitter, jitter, x.size) * h
    y = y + rng.uniform(-jitter, jitter, y.size) * h
    inside = ((np.hypot(x, y) < 1.0 - 0.5 * h) & (np.hypot(x, y) > rings[-1] + 0.5 * h)
              & (y > 0.5 * h)
              & (x * math.sin(phi) - y * math.cos(phi) > 0.5 * h))
    pts.append(np.column_stack([x[inside], y[inside]]))
    pts = np.concatenate(pts)
    tri = Delaunay(pts).simplices.astype(np.int64)
    p = pts[tri]
    u, v = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    tri = tri[np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]) > 1e-9 * h * h]
    return Pattern.from_arrays(pts, tri, source=f"jittered_sector({angle}, {spacing}, "
                               f"seed={seed})")


def cylinder_problem(size: str, mesh: str = "grid"):
    nx, ny = CYLINDER_GRIDS[size]
    pattern = (rectangle(1.0, 0.25, nx, ny) if mesh == "grid"
               else jittered_rectangle(1.0, 0.25, nx, ny))
    sheet = SheetModel(pattern)
    u, v = sheet.rest[:, 0], sheet.rest[:, 1]
    radius = 1.0 / (2.0 * math.pi)  # circumference 1: A and B meet
    exact = np.column_stack([radius * np.sin(2 * math.pi * u), v,
                             radius * (1.0 - np.cos(2 * math.pi * u))])
    a = sheet.pattern.nearest_vertex([0.0, 0.125])[0]
    b = sheet.pattern.nearest_vertex([1.0, 0.125])[0]
    return sheet, a, b, exact


def cone_problem(size: str, mesh: str = "grid"):
    if mesh == "grid":
        angle = CONE_ANGLE
        nr, na = CONE_GRIDS[size]
        sheet = SheetModel(sector(1.0, angle, nr, na))
    else:
        angle = DELAUNAY_CONE_ANGLE
        sheet = SheetModel(jittered_sector(angle, DELAUNAY_SPACING[size]))
    r = sheet.rest
    ell, psi = np.hypot(r[:, 0], r[:, 1]), np.arctan2(r[:, 1], r[:, 0])
    phi = math.radians(angle)
    base = phi / (2.0 * math.pi)  # slant 1: base radius of the closed cone
    height = math.sqrt(1.0 - base * base)
    theta = psi * (2.0 * math.pi / phi)
    exact = np.column_stack([ell * base * np.cos(theta), ell * base * np.sin(theta),
                             -height * ell])
    a = sheet.pattern.nearest_vertex([1.0, 0.0])[0]
    b = sheet.pattern.nearest_vertex([math.cos(phi), math.sin(phi)])[0]
    return sheet, a, b, exact


SHAPES = {"cylinder": cylinder_problem, "cone": cone_problem}


def shape_errors(positions: np.ndarray, exact: np.ndarray, size: float) -> dict:
    """Shape error after the best rigid motion onto the exact surface or its mirror."""
    best = None
    for mirror in (1.0, -1.0):
        target = exact * np.array([1.0, 1.0, mirror])
        err = metrics.shape_error(metrics.rigid_align(positions, target), target, size)
        if best is None or err["rms_shape_error"] < best["rms_shape_error"]:
            best = err
    return best


def run_shape(kind: str, size: str, method: str, shaped: bool, cap: float,
              mesh: str = "grid") -> dict:
    """Shape (or not) and ``solve`` to TOLERANCE, in chunks of growing max_iterations
    until the tolerance or ``cap`` seconds; everything after the grab is timed."""
    sheet, a, b, exact = SHAPES[kind](size, mesh)
    sim = Simulator(sheet, method=method)
    sim.grab([a, b])
    chunk = float(CHUNK.get(method, 20))
    t0 = time.perf_counter()
    if shaped:
        shape_simulator(sim, kind, a, b, distance=0.0)
    else:
        sim.set_target(b, sim.positions[a].copy())  # A is held where it was grabbed
    shaped_s = time.perf_counter() - t0
    iterations = 0
    while True:
        t1 = time.perf_counter()
        iterations += sim.solve(tolerance=TOLERANCE, max_iterations=int(chunk))
        now = time.perf_counter()
        # stop at the tolerance, or before a chunk that would run far past the cap
        if sim.max_strain() < TOLERANCE or now - t0 + CHUNK_GROWTH * (now - t1) > 1.5 * cap:
            break
        chunk *= CHUNK_GROWTH
    elapsed = time.perf_counter() - t0
    strain = sim.max_strain()
    err = shape_errors(sim.positions, exact, sheet.size)
    return {"shape": kind, "mesh": mesh, "size": size, "n_vertices": sheet.n_vertices,
            "method": method, "shaped": shaped, "time_s": elapsed, "shaping_s": shaped_s,
            "iterations": iterations, "max_strain": strain,
            "converged": bool(strain < TOLERANCE), **err}


def table(rows: list[dict], target: float | None) -> str:
    """Markdown: a row per run, then the target against the median run's time."""
    out = ["| run | shape, mesh, vertices | method | time to 1e-6 | iterations | max strain | "
           "shape error rms / max |", "|---|---|---|---|---|---|---|"]
    for i, r in enumerate(rows, 1):
        out.append(f"| {i} | {r['shape']}, {r['mesh']}, {r['n_vertices']} | {r['method']} | "
                   f"{r['time_s']:.2f} s{'' if r['converged'] else ' (not reached)'} | "
                   f"{r['iterations']} | {r['max_strain']:.1e} | "
                   f"{r['rms_shape_error']:.1e} / {r['max_shape_error']:.1e} |")
    median = float(np.median([r["time_s"] for r in rows]))
    if target is not None:
        met = all(r["converged"] for r in rows) and median < target
        out += ["", f"Target: the shaped {rows[0]['size']} pattern solved to 1e-6 within "
                f"{target:g} s: median {median:.2f} s over {len(rows)} runs, "
                f"**{'met' if met else 'missed'}**."]
    return "\n".join(out)


def main(argv=None) -> str:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kind", default="cone", choices=sorted(SHAPES))
    ap.add_argument("--size", default="100k")
    ap.add_argument("--mesh", default="delaunay", choices=("grid", "delaunay"))
    ap.add_argument("--method", default="auto")
    ap.add_argument("--cap", type=float, default=300.0, help="seconds")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    run_shape(a.kind, "warmup", a.method, True, 5.0, a.mesh)  # kernels compiled
    rows = [run_shape(a.kind, a.size, a.method, True, a.cap, a.mesh)
            for _ in range(max(a.repeats, 1))]
    text = table(rows, TARGET_S.get(a.size) if a.mesh == "delaunay" else None)
    print(text)
    return text


if __name__ == "__main__":
    main()

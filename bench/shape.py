"""The shape case: a strip rolled to a closed cylinder, a sector closed to a cone.

Each is solved from the developable initial shape (``Simulator.cylinder`` /
``Simulator.cone``, the shaping issue) and without it (B's target simply set onto A),
by each paperpbd solver, and judged by the final max strain, the shape error against
the exact surface (after the best rigid motion, either side) and the time.
"""

from __future__ import annotations

import math
import time

import numpy as np

from paperpbd import metrics
from paperpbd.pattern.generate import rectangle, sector
from paperpbd.sheet import SheetModel
from paperpbd.simulator import Simulator

#: size label -> grid of the cylinder strip (nx, ny) and of the cone sector (n_radial, n_angular)
CYLINDER_GRIDS = {"1k": (64, 16), "10k": (200, 50)}
CONE_GRIDS = {"1k": (24, 40), "10k": (75, 135)}
CONE_ANGLE = 120.0
TOLERANCE = 1e-4


def cylinder_problem(size: str):
    nx, ny = CYLINDER_GRIDS[size]
    sheet = SheetModel(rectangle(1.0, 0.25, nx, ny))
    u, v = sheet.rest[:, 0], sheet.rest[:, 1]
    radius = 1.0 / (2.0 * math.pi)  # circumference 1: A and B meet
    exact = np.column_stack([radius * np.sin(2 * math.pi * u), v,
                             radius * (1.0 - np.cos(2 * math.pi * u))])
    a = sheet.pattern.nearest_vertex([0.0, 0.125])[0]
    b = sheet.pattern.nearest_vertex([1.0, 0.125])[0]
    return sheet, a, b, exact


def cone_problem(size: str):
    nr, na = CONE_GRIDS[size]
    sheet = SheetModel(sector(1.0, CONE_ANGLE, nr, na))
    r = sheet.rest
    ell, psi = np.hypot(r[:, 0], r[:, 1]), np.arctan2(r[:, 1], r[:, 0])
    phi = math.radians(CONE_ANGLE)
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


def run_shape(kind: str, size: str, method: str, shaped: bool, cap: float) -> dict:
    sheet, a, b, exact = SHAPES[kind](size)
    sim = Simulator(sheet, method=method, iterations=1, tolerance=TOLERANCE)
    sim.grab([a, b])
    chunk = 1 if method in ("newton", "hybrid") else 50
    t0 = time.perf_counter()
    if shaped:
        getattr(sim, kind)(a, b, distance=0.0)
    else:
        sim.set_target(b, sim.control.target_of(a).copy())
    iterations = 0
    while time.perf_counter() - t0 < cap:
        iterations += sim.solve(tolerance=TOLERANCE, max_iterations=chunk)
        if not sim.max_strain() >= TOLERANCE:
            break
    elapsed = time.perf_counter() - t0
    err = shape_errors(sim.positions, exact, sheet.size)
    return {"shape": kind, "size": size, "n_vertices": sheet.n_vertices, "method": method,
            "shaped": shaped, "time_s": elapsed, "iterations": iterations,
            "max_strain": sim.max_strain(), **err}

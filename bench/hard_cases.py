"""Measured outcome of each hard case of the stability suite (issue 6), as a table.

    python bench/hard_cases.py

Each row: the case, max edge strain under load, grab residual (distance of grabbed
vertices to their requested targets), whether anything went non-finite, and frames
to recover (max strain back under 1e-3) after the load is removed.
"""

from __future__ import annotations

import numpy as np

import paperpbd as pp


def ends(p):
    return p.nearest_vertex([0, 0.125])[0], p.nearest_vertex([1, 0.125])[0]


def recover(sim, limit=1e-3, max_frames=50):
    for f in range(max_frames + 1):
        if sim.max_strain() < limit:
            return f
        sim.step()
    return None


def row(name, sim, recovered="-"):
    r = pp.metrics.grab_residual(sim.positions, sim.control.grabbed, sim.control.targets)
    return (name, sim.max_strain(), r, bool(np.isfinite(sim.positions).all()), recovered)


def main() -> None:
    strip = pp.patterns.rectangle(1, 0.25, 40, 10)
    sheet = pp.SheetModel(strip)
    a, b = ends(strip)
    rows = []
    for method in ("newton", "gs"):
        sim = pp.Simulator(sheet, method=method)
        sim.grab([b])
        sim.set_target(b, [11.0, 0.125, 3.0])
        sim.step()
        rows.append(row(f"{method}: one point jerked 10 sheet sizes in one frame", sim))
    sim = pp.Simulator(sheet, method="newton")
    sim.grab([a, b])
    sim.drag(b, [2.0, 0.125, 0.0], 5)
    taut = row("two points pulled 2x apart (infeasible)", sim)
    sim.drag(b, [0.8, 0.125, 0.2], 5)
    rows.append(taut[:4] + (f"{recover(sim)} (after coming back in reach)",))
    square = pp.SheetModel(pp.patterns.rectangle(1, 1, 8, 8))
    for method in ("newton", "gs"):
        sim = pp.Simulator(square, method=method)
        loop = square.boundary_loops[0]
        sim.grab(loop)
        c = sim.positions[loop].mean(0)
        for v in loop:
            sim.set_target(v, c)
        sim.step()
        r = row(f"{method}: all boundary points driven to one point", sim)
        sim.release()
        rows.append(r[:4] + (recover(sim, max_frames=200),))
    sim = pp.Simulator(sheet, method="newton")
    sim.grab([a, b])
    sim.drag(b, sim.positions[a].copy(), 20)
    r = row("target exactly at the other grabbed point (20 frames)", sim)
    sim.release([b])
    rows.append(r[:4] + (recover(sim),))
    for scale in (1e-3, 1e3):
        p = pp.Pattern.from_arrays(strip.rest * scale, strip.triangles)
        s = pp.Simulator(pp.SheetModel(p), method="newton")
        s.grab([a, b])
        s.drag(b, np.array([0.55, 0.125, 0.35]) * scale, 40)
        s.solve(1e-6, 200)
        rows.append(row(f"scale {scale:g}, drag + solve(1e-6)", s))
    rest = strip.rest.copy()
    rest[np.isclose(rest[:, 0], 0.5), 0] = 0.475 + 0.025 / 1000
    rest[np.isclose(rest[:, 0], 0.75), 0] = 0.725 + 1e-9
    sl = pp.SheetModel(pp.Pattern.from_arrays(rest, strip.triangles))
    sim = pp.Simulator(sl, method="newton")
    sim.grab([a, b])
    sim.drag(b, [0.7, 0.125, 0.3], 20)
    sim.solve(1e-6, 200)
    rows.append(row("slivers (aspect 1000) and 1e-9 edges, drag + solve", sim))
    for k in (0.0, 1e6):
        sim = pp.Simulator(sheet, method="newton", bend_stiffness=k)
        sim.grab([a, b])
        sim.drag(b, [0.55, 0.125, 0.35], 40)
        sim.solve(1e-5, 200)
        rows.append(row(f"bend stiffness {k:g}, drag + solve(1e-5)", sim))
    small = pp.SheetModel(pp.patterns.rectangle(1, 0.25, 8, 2))
    a2, b2 = ends(small.pattern)
    sim = pp.Simulator(small, method="newton")
    sim.grab([a2, b2])
    sim.set_target(b2, [0.7, 0.125, 0.3])
    sim.step()
    rows.append(row("0-frame drag (a jump)", sim))
    sim.drag(b2, [0.9, 0.125, 0.1], 10_000)
    rows.append(row("10,000-frame drag", sim))
    print("| case | max strain | grab residual | finite | frames to recover |")
    print("|---|---|---|---|---|")
    for name, strain, res, finite, rec in rows:
        print(f"| {name} | {strain:.2g} | {res:.2g} | {finite} | {rec} |")


if __name__ == "__main__":
    main()

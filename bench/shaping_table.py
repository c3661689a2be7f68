"""Shaping benchmark: paper vs exact variants on the bundled scenes, and call timings.

    python bench/shaping_table.py                 # both tables, JSON to out/shaping_table.json
    python bench/shaping_table.py --skip-scenes   # only the 10k-vertex timings

Table 1 plays every bundled paper-figure scene (assets/scenes/fig1*.json) once per
variant (every "variant" in its shaping steps set to exact, then paper; scenes without
shaping once) and reports the shape error against the exact surface where one exists
(the circular cylinder / cone of the chord asked for; for the diagonal and slit rolls
the exact isometric roll map), the largest edge strain seen in any frame (what the
shaping left for the solver), the final strain, the solver iterations and the wall time.
Table 2 times each shaping call on patterns of about 10,000 vertices (JIT warmed first,
best of 5).
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

import numpy as np

from paperpbd import metrics
from paperpbd.pattern.generate import rectangle, sector
from paperpbd.scene import parse_scene, run_scene
from paperpbd.shaping import cone, cylinder, exact_turn, influence_range, nonrotating
from paperpbd.shaping.common import spring_correction
from paperpbd.shaping.cone import exact_sin_beta
from paperpbd.shaping.cylinder import roll_map
from paperpbd.sheet import SheetModel

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "assets" / "scenes"


# ---------------------------------------------------------------------------- exact shapes


def _cylinder(rest, chord, length=1.0, mid=0.5):
    turn = exact_turn(length, chord)
    s, t = rest[:, 0], rest[:, 1] - mid
    r = length / turn
    return np.column_stack([r * np.sin(s / r), t, r * (np.cos(s / r) - 1)])


def _cone(rest, angle_deg, chord):
    phi = np.radians(angle_deg)
    sb = exact_sin_beta(1.0, 1.0, phi, chord)
    l = np.linalg.norm(rest, axis=1)
    psi = np.mod(np.arctan2(rest[:, 1], rest[:, 0]), 2 * np.pi)
    psi[l < 1e-12] = 0.0
    return np.column_stack([l * sb * np.cos(psi / sb), l * sb * np.sin(psi / sb),
                            -l * np.sqrt(1 - sb * sb)])


def _roll(scene, a_xy, b_xy, chord):
    p = scene.pattern
    a, b = p.nearest_vertex(a_xy)[0], p.nearest_vertex(b_xy)[0]
    return roll_map(scene.sheet, a, b, chord, "exact")[0]


EXACT = {  # scene file -> (description, exact positions from the scene)
    "fig11_compress.json": ("circular cylinder, chord 0.4",
                            lambda sc: _cylinder(sc.pattern.rest, 0.4)),
    "fig12_compress_cylinder.json": ("circular cylinder, chord 0.4",
                                     lambda sc: _cylinder(sc.pattern.rest, 0.4)),
    "fig12a_twist.json": ("isometric roll about the diagonal, chord 0.5",
                          lambda sc: _roll(sc, [0, 0], [1, 1], 0.5)),
    "fig12b_slit.json": ("isometric roll with flat tongues, chord 0.3",
                         lambda sc: _roll(sc, [1, 0], [1, 1], 0.3)),
    "fig13_cone.json": ("cone of base radius S / (pi c)",
                        lambda sc: _cone(sc.pattern.rest, 120.0, 0.0)),
}


def _set_variant(raw, variant):
    raw = copy.deepcopy(raw)
    found = False
    for step in raw["steps"]:
        (kind, spec), = step.items()
        target = spec.get("shape") if kind == "drag" else spec if kind in ("cylinder",
                                                                           "cone") else None
        if isinstance(target, dict):
            target["variant"] = variant
            found = True
    return raw, found


def scene_rows() -> list[dict]:
    rows = []
    for path in sorted(SCENES.glob("fig1*.json")):
        raw = json.loads(path.read_text())
        for variant in ("exact", "paper"):
            changed, shaped = _set_variant(raw, variant)
            if not shaped and variant == "paper":
                continue
            sc = parse_scene(changed, source=str(path), scene_dir=path.parent)
            t0 = time.perf_counter()
            run = run_scene(sc)
            wall = time.perf_counter() - t0
            x = run.sim.positions
            row = {"scene": path.name, "variant": variant if shaped else "none",
                   "vertices": sc.pattern.n_vertices,
                   "max_frame_strain": max(run.frame_max_strain, default=0.0),
                   "final_strain": run.sim.max_strain(),
                   "iterations": run.sim.total_iterations,
                   "max_dihedral_deg": float(np.degrees(np.nanmax(
                       metrics.dihedral_angles(sc.sheet, x)))),
                   "max_residual": metrics.grab_residual(x, run.sim.control.grabbed,
                                                         run.sim.control.targets),
                   "wall_s": wall}
            if path.name in EXACT:
                what, exact_of = EXACT[path.name]
                exact = exact_of(sc)
                aligned = metrics.rigid_align(x, exact)
                # every figure pattern has unit length scale (square side, sector radius)
                row.update(exact=what, **metrics.shape_error(aligned, exact, 1.0))
            rows.append(row)
            print(_row_text(row), flush=True)
    return rows


def _row_text(r) -> str:
    err = f"{r['rms_shape_error']:.2e}" if "rms_shape_error" in r else "-"
    return (f"| {r['scene']} | {r['variant']} | {r['vertices']} | {err} | "
            f"{r['max_frame_strain']:.2e} | {r['final_strain']:.2e} | {r['iterations']} | "
            f"{r['max_dihedral_deg']:.1f} | {r['max_residual']:.1e} | {r['wall_s']:.1f} |")


SCENE_HEADER = ("| scene | variant | vertices | RMS shape error | max frame strain | "
                "final strain | solver iterations | max dihedral (deg) | grab residual | "
                "wall (s) |\n|---|---|---|---|---|---|---|---|---|---|")


# ---------------------------------------------------------------------------- timings


def _best(fn, repeat=5) -> float:
    fn()  # warm (JIT, caches)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def timing_rows() -> list[dict]:
    rows = []
    strip = rectangle(1.0, 0.25, 199, 49)  # 200 x 50 = 10,000 vertices
    s = SheetModel(strip)
    a, b = strip.nearest_vertex([0, 0.125])[0], strip.nearest_vertex([1, 0.125])[0]
    flat = s.flat_positions()
    rolled = cylinder(s, flat, a, b, distance=0.5).positions
    sec = sector(1.0, 120.0, 100, 99)  # 1 + 100 x 100 = 10,001 vertices
    c = SheetModel(sec)
    ca = sec.nearest_vertex([1, 0])[0]
    cb = sec.nearest_vertex([np.cos(np.radians(120)), np.sin(np.radians(120))])[0]
    apex = sec.nearest_vertex([0, 0])[0]
    coned = cone(c, c.flat_positions(), ca, cb, distance=0.5, apex=apex).positions
    half = sec.nearest_vertex([0.5, 0])[0]
    narrow = sector(1.0, 60.0, 100, 99)  # the paper's apex rule fails: fallback search
    n = SheetModel(narrow)
    na = narrow.nearest_vertex([1, 0])[0]
    nb = narrow.nearest_vertex([np.cos(np.radians(60)), np.sin(np.radians(60))])[0]
    cases = [
        ("cylinder exact, flat sheet (placed)", s,
         lambda: cylinder(s, flat, a, b, distance=0.3, variant="exact")),
        ("cylinder paper, flat sheet (placed)", s,
         lambda: cylinder(s, flat, a, b, distance=0.3, variant="paper")),
        ("cylinder exact, bent sheet (composed + correction)", s,
         lambda: cylinder(s, rolled, a, b, distance=0.3, variant="exact")),
        ("non-rotating regions (segment test, all vertices)", s,
         lambda: nonrotating(s, a, b)),
        ("cone exact, flat sheet, apex search", c,
         lambda: cone(c, c.flat_positions(), ca, cb, distance=0.0, variant="exact")),
        ("cone exact, flat 60 degree sector, apex fallback search", n,
         lambda: cone(n, n.flat_positions(), na, nb, distance=0.0, variant="exact")),
        ("cone exact, flat sheet, apex given", c,
         lambda: cone(c, c.flat_positions(), ca, cb, distance=0.0, apex=apex)),
        ("cone paper, flat sheet, apex given", c,
         lambda: cone(c, c.flat_positions(), ca, cb, distance=0.0, apex=apex,
                      variant="paper")),
        ("cone exact, bent sheet (several cones: range, moves, correction)", c,
         lambda: cone(c, coned, ca, cb, distance=0.0, apex=half)),
        ("influence range (segment test, all vertices)", c,
         lambda: influence_range(c, apex)),
        ("spring correction eq. 9, 50 sweeps", c,
         lambda: spring_correction(c, coned.copy(), np.ones(c.n_vertices, bool), 50)),
    ]
    for name, sheet, fn in cases:
        t = _best(fn)
        rows.append({"call": name, "vertices": sheet.n_vertices, "seconds": t})
        print(f"| {name} | {sheet.n_vertices} | {t * 1e3:.1f} |", flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "out" / "shaping_table.json"))
    ap.add_argument("--skip-scenes", action="store_true")
    ap.add_argument("--skip-timings", action="store_true")
    args = ap.parse_args(argv)
    result = {}
    if not args.skip_scenes:
        print(SCENE_HEADER)
        result["scenes"] = scene_rows()
    if not args.skip_timings:
        print("\n| shaping call | vertices | ms (best of 5) |\n|---|---|---|")
        result["timings"] = timing_rows()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The 10k drags on several jittered meshes: is a benchmark row one mesh's luck?

The benchmark's jittered strips are one Delaunay mesh (cases.JITTER_SEED).  Here each
jittered drag (the point drag, its isometric twin, the edge drag on the jittered strip)
runs on that mesh and on meshes of other seeds, with ``auto`` at the targets' budget
(1000 iterations to 1e-3 a frame), all its frames: the median, p90 and slowest frame,
the worst frame's strain, the steps, and the largest angle between neighbouring faces
over the frames (a fold where paper should bend).

    python bench/meshes.py [--size 10k] [--seeds 20261215,0,1,2] [--frames 120]
                           [--cases point-drag,point-drag-isometric,drag-irregular]

``--cases point-drag-L,point-drag-star,point-drag-disk`` runs the same point drag on
pieces meshed by Triangle as a pattern file is (bench/cases.py ``piece_drag``), where
the seed draws the two grabbed vertices (the mesh is the piece's own).

Prints a markdown table, each row against the issue's target for its size (bench/docs.py
puts the 10k one in docs/benchmarks.md, and the 100k point drag on the benchmark's mesh).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench import cases, runner  # noqa: E402
from bench.methods import PaperpbdMethod  # noqa: E402
from bench.report import DRAG_TARGET_S, POINT_DRAG_TARGET_S, duration  # noqa: E402

CASES = ("point-drag", "point-drag-isometric", "drag-irregular")
SEEDS = (cases.JITTER_SEED, 0, 1, 2)
#: the point drags of Triangle-meshed pieces (cases.piece_drag), each seed another pair
#: of grabs: ``--cases`` takes them too (bench/docs.py's ``pieces`` part)
PIECE_CASES = tuple(f"point-drag-{name}" for name in cases.PIECES)
PIECE_SEEDS = (0, 1)
BUDGET, TOLERANCE = 1000, 1e-3


def run(case: str, size: str, seed: int, frames: int) -> dict:
    """One drag with ``auto``: its frames' times, strains and angles.  ``seed``: the
    jittered strip's mesh, or a piece's grabs (PIECE_CASES)."""
    piece = case.removeprefix("point-drag-")
    if piece in cases.PIECES:
        p = cases.piece_drag(piece, size, cases.DRAG_FRAMES, frames, seed=seed)
    else:
        p = cases.drag(size, cases.DRAG_FRAMES, frames, irregular=True,
                       points=case.startswith("point"), isometric=case.endswith("isometric"),
                       seed=seed)
    m = PaperpbdMethod("auto")
    angles = []
    r = runner.run_drag(m, p, BUDGET, math.inf, TOLERANCE,
                        on_frame=lambda x: angles.append(runner.max_dihedral_deg(p, x)))
    solver = m.sim.solver
    return {**r, "size": size, "seed": seed, "n_vertices": p.sheet.n_vertices,
            "total_s": float(sum(r["frame_s"])), "pd_steps": solver.pd_steps,
            "gn_steps": solver.gn_steps + solver.patch_steps,
            "worst_angle_deg": float(max(angles))}


def target(r: dict) -> str:
    """The issue's target for the row's case and size (the edge drag's for the jittered
    edge drag), met or missed: a median frame under it, every frame under 1e-3."""
    limits = DRAG_TARGET_S if r["case"] == "drag-irregular" else POINT_DRAG_TARGET_S
    limit = limits.get(r["size"])
    if limit is None:
        return "-"
    met = r["frames_over"] == 0 and r["median_frame_s"] < limit
    return f"< {1e3 * limit:.0f} ms: {'met' if met else 'missed'}"


def table(rows: list[dict]) -> str:
    ms = duration
    out = ["| case | seed (vertices) | frame p50 / p90 / max | all frames | worst max "
           "strain, frames over 1e-3 | PD / Gauss-Newton steps | worst angle between faces "
           "| target |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['case']} | {r['seed']} ({r['n_vertices']}) | {ms(r['median_frame_s'])}"
                   f" / {ms(r['p90_frame_s'])} / {ms(r['max_frame_s'])} | {ms(r['total_s'])} | "
                   f"{r['max_strain']:.1e}, {r['frames_over']} | {r['pd_steps']} / "
                   f"{r['gn_steps']} | {r['worst_angle_deg']:.0f} deg | {target(r)} |")
    return "\n".join(out)


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="10k", choices=sorted(cases.DRAG_GRIDS))
    ap.add_argument("--seeds", default=",".join(str(s) for s in SEEDS))
    ap.add_argument("--frames", type=int, default=cases.DRAG_FRAMES)
    ap.add_argument("--cases", default=",".join(CASES))
    a = ap.parse_args(argv)
    run("point-drag", "1k", 1, 3)  # kernels compiled, caches warm
    rows = [run(case, a.size, int(seed), a.frames)
            for case in a.cases.split(",") for seed in a.seeds.split(",")]
    text = table(rows)
    print(text)
    return text


if __name__ == "__main__":
    main()

"""The point drag on a small sheet, where ``auto`` is newton: an 855-vertex jittered strip
(the benchmark's point-drag case on a 56 x 14 grid), 60 frames of the half circle at the
Simulator's frame budget, each solver, the bend links and the isometric energy.

    python bench/small_point_drag.py [--frames 60]

Prints, per solver and material: median frame time, worst max strain over the frames,
and the final max angle between neighbouring faces (a fold next to the grabs shows
there; solvers/newton.py's DAMPING_METRIC has the figures).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench import cases, runner  # noqa: E402
from bench.methods import PaperpbdMethod, simulator_defaults  # noqa: E402

#: the strip's cells: 57 x 15 grid points, 855 vertices (at most GN_MAX_VERTICES)
SMALL_GRID = (56, 14)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    args = parser.parse_args(argv)
    cases.DRAG_GRIDS.setdefault("small", SMALL_GRID)
    budget, tolerance = simulator_defaults()
    print("| solver | material | median frame | worst max strain | final max dihedral |\n"
          "|---|---|---|---|---|")
    for isometric in (False, True):
        for method in ("newton", "hybrid", "pd"):
            p = cases.drag("small", run_frames=args.frames, irregular=True, points=True,
                           isometric=isometric)
            r = runner.run_drag(PaperpbdMethod(method), p, budget, 1e9, tolerance)
            print(f"| {method} | {'isometric' if isometric else 'bend links'} | "
                  f"{1e3 * r['median_frame_s']:.1f} ms | {r['max_strain']:.1e} | "
                  f"{r['final_max_dihedral_deg']:.0f} deg |", flush=True)


if __name__ == "__main__":
    main()

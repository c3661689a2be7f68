"""Net assembly through what a user runs: each model unfolded (`unfold`), its scene
played by the scene runner with the default method, and the result compared with the
model after a rigid fit; and one straight line folded on a 770-vertex square, with the
fold's rigid motion (shaping/rigid_fold.py, what a fold step does), with its frames
continuing each region's last motion instead (what a crease pattern with loops gets),
and with the solver alone, in the same run.

    python bench/assembly.py

Prints one line per model: net size, pieces, method, the largest vertex distance from
the model and seam gap (in edge lengths), strain, crease error, iterations and the
wall time of the run; then one line per way of folding the square."""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.test_assemble_run import assemble  # noqa: E402
from tests.test_rigid_fold import MAP_FOLD_SVG  # noqa: E402
from tests.test_unfold import bumpy_sphere, cube, icosahedron, octahedron  # noqa: E402

from paperpbd.scene import parse_scene, run_scene  # noqa: E402
from paperpbd.shaping import rigid_fold  # noqa: E402


def main() -> None:
    for name, solid in [("cube", cube), ("octahedron", octahedron),
                        ("icosahedron", icosahedron), ("bumpy sphere", bumpy_sphere)]:
        points, faces = solid()[:2]
        t = time.perf_counter()
        run, r = assemble(Path(tempfile.mkdtemp()), points, faces)
        m = run.metrics()
        print(f"{name}: {len(faces)} faces, {m['vertices']} net vertices, {m['pieces']} "
              f"piece(s), method {m['method']}, position error {r['position_error']:.2g} "
              f"edges, seam gap {r['seam_gap']:.2g} edges, strain {r['strain']:.2g}, crease "
              f"error {m['max_crease_error_deg']:.2g} deg, {m['iterations']} iterations, "
              f"run {m['wall_time']:.2f} s (with loading {time.perf_counter() - t:.2f} s)")
    one_line_fold()


def one_line_fold(spacing: float = 5.0) -> None:
    """The 100 x 100 map-fold square of tests/test_rigid_fold.py held at one point, its
    line x = 50 folded to 90 degrees in 20 frames, then solved to 1e-6 (at most 500
    iterations)."""
    folder = Path(tempfile.mkdtemp())
    (folder / "map.svg").write_text(MAP_FOLD_SVG)
    raw = {"pattern": {"file": "map.svg", "spacing": spacing},
           "steps": [{"grab": [{"near": [25, 25]}]},
                     {"fold": {"creases": {"near": [50, 75]}, "angle": 90, "frames": 20}},
                     {"solve": {"tolerance": 1e-6, "max_iterations": 500}}]}
    plan, continued = rigid_fold.plan, rigid_fold.RegionMotion.continued
    ways = (("rigid motion", plan, continued),
            ("each region's last motion continued", lambda *a: None, continued),
            ("solver alone", lambda *a: None, lambda *a: None))
    for how, fold_plan, fold_continued in ways:
        rigid_fold.plan, rigid_fold.RegionMotion.continued = fold_plan, fold_continued
        try:
            run = run_scene(parse_scene(raw, "fold.json", folder))
        finally:
            rigid_fold.plan, rigid_fold.RegionMotion.continued = plan, continued
        m, solve = run.metrics(), run.solves[-1]
        print(f"one line folded, {how}: {m['vertices']} vertices, method {m['method']}, "
              f"{m['iterations']} iterations, run {m['wall_time']:.2f} s, residual "
              f"{solve['residual']:.2g} ({'converged' if solve['converged'] else 'not converged'}"
              f"), crease error {m['max_crease_error_deg']:.2g} deg, strain {m['max_strain']:.2g}")


if __name__ == "__main__":
    main()

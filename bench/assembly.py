"""Net assembly through what a user runs: each model unfolded (`unfold`), its scene
played by the scene runner with the default method, and the result compared with the
model after a rigid fit.

    python bench/assembly.py

Prints one line per model: net size, pieces, method, the largest vertex distance from
the model and seam gap (in edge lengths), strain, crease error, iterations and the
wall time of the run."""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.test_assemble_run import assemble  # noqa: E402
from tests.test_unfold import bumpy_sphere, cube, icosahedron, octahedron  # noqa: E402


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


if __name__ == "__main__":
    main()

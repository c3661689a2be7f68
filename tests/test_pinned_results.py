"""The constraints-as-data refactor (issue 10) changed no result: final positions of a
few bundled scenes, one per solver path (newton, hybrid's Gauss-Newton and PD phases,
gs), equal those the code gave before it (commit 24d93e6, stored in
tests/data/pinned_positions.npz by running these scenes there)."""

from pathlib import Path

import numpy as np
import pytest

from paperpbd.scene import load_scene, parse_scene, run_scene

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = np.load(ROOT / "tests" / "data" / "pinned_positions.npz")

PINNED = {
    "strip_drag__newton": ("assets/scenes/strip_drag.json", "newton"),
    "fig11_compress": ("assets/scenes/fig11_compress.json", None),
    "strip_free_drag": ("assets/scenes/strip_free_drag.json", None),
    "strip_drag__hybrid": ("assets/scenes/strip_drag.json", "hybrid"),
    "fig11_shear__gs": ("assets/scenes/fig11_shear.json", "gs"),
    # 1525 vertices: above GN_MAX_VERTICES, so hybrid runs PD steps and its prediction
    "hybrid_pd_1500": ({"pattern": {"generator": "rectangle", "width": 2.0, "height": 0.5,
                                    "nx": 60, "ny": 24},
                        "solver": {"method": "hybrid", "iterations": 10},
                        "steps": [{"grab": [{"near": [0, 0.25]}, {"near": [2, 0.25]}]},
                                  {"drag": {"vertex": {"near": [2, 0.25]}, "to": [1.2, 0.25, 0.5],
                                            "frames": 6}},
                                  {"solve": {"tolerance": 1e-4, "max_iterations": 60}}]}, None),
}


@pytest.mark.parametrize("key", sorted(PINNED))
def test_scene_gives_the_pinned_result(key):
    source, method = PINNED[key]
    scene = load_scene(ROOT / source) if isinstance(source, str) else parse_scene(source)
    if method is not None:
        scene.method = method
    x = run_scene(scene).sim.positions
    # "to rounding": the same operations in the same order give the same bits; 1e-9 of
    # the sheet size leaves room for a reordered floating-point sum, nothing more
    assert np.abs(x - REFERENCE[key]).max() <= 1e-9 * scene.pattern.size

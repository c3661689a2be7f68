"""Every bundled scene runs to its end with its own settings and leaves paper (issue 13:
``rect10k_drag60.json`` once ran for more than ten minutes).  Their times are measured
by ``for s in assets/scenes/*.json; do time python -m paperpbd run $s -q; done``, not
asserted here (shared machines)."""

from pathlib import Path

import numpy as np
import pytest

from paperpbd import metrics
from paperpbd.scene import load_scene, run_scene

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "assets" / "scenes").glob("*.json"))
#: scenes that show what goes wrong without shaping (the paper's Fig. 11): crumpled
CRUMPLED = {"fig11_compress", "fig11_shear", "strip_free_drag"}


@pytest.mark.slow
@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_bundled_scene_runs_to_its_end(path):
    scene = load_scene(path)
    run = run_scene(scene)
    x = run.sim.positions
    assert np.isfinite(x).all()
    strain = float(metrics.edge_strain(scene.sheet, x).max())
    assert strain < (1e-1 if path.stem in CRUMPLED else 1e-2), strain

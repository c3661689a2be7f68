"""Outputs are atomic, inputs are never overwritten, states reload exactly, runs repeat."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import paperpbd as pp
from paperpbd.errors import PaperpbdError

ROOT = Path(__file__).resolve().parents[1]


def _scene(tmp_path, frames=10, nx=20):
    raw = {"pattern": {"generator": "rectangle", "width": 1, "height": 0.25, "nx": nx,
                       "ny": nx // 4},
           "solver": {"method": "newton"},
           "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                     {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.6, 0.125, 0.3],
                               "frames": frames}},
                     {"solve": {"tolerance": 1e-6}}]}
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(raw))
    return path


def test_runs_are_deterministic(tmp_path):
    scene = pp.load_scene(_scene(tmp_path))
    a, b = pp.run_scene(scene), pp.run_scene(scene)
    assert np.array_equal(a.sim.positions, b.sim.positions)
    ma, mb = a.metrics(), b.metrics()
    ma.pop("wall_time"), mb.pop("wall_time")
    assert ma == mb


def test_saved_state_reloads_to_identical_arrays(tmp_path):
    run = pp.run_scene(pp.load_scene(_scene(tmp_path)))
    run.sim.save(tmp_path / "state.npz")
    sim = run.scene.simulator()
    sim.load(tmp_path / "state.npz")
    for name in ("positions", "grabbed", "targets"):
        assert np.array_equal(getattr(sim.state, name), getattr(run.sim.state, name))
    other = pp.Simulator(pp.SheetModel(pp.patterns.rectangle(1, 1, 3, 3)))
    with pytest.raises(PaperpbdError, match="belongs to a different pattern"):
        other.load(tmp_path / "state.npz")
    (tmp_path / "junk.npz").write_text("junk")
    with pytest.raises(PaperpbdError, match="not a paperpbd state file"):
        other.load(tmp_path / "junk.npz")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_interrupted_run_leaves_the_old_output(tmp_path, sig):
    # far more frames than run in the few seconds before the signal (a 40 x 10 strip
    # does a few thousand frames a second)
    scene = _scene(tmp_path, frames=1_000_000, nx=40)
    out = tmp_path / "out.vtu"
    out.write_text("old result")
    proc = subprocess.Popen([sys.executable, "-m", "paperpbd", "run", str(scene), "-o", str(out),
                             "--metrics", str(tmp_path / "m.json")], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)  # well inside the drag
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert out.read_text() == "old result"
    assert not (tmp_path / "m.json").exists()
    if sig == signal.SIGINT:
        assert "Traceback" not in err and "interrupted" in err
        assert sorted(os.listdir(tmp_path)) == ["out.vtu", "scene.json"]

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
    assert np.array_equal(sim.positions, run.sim.positions)
    for name in ("grabbed", "targets"):
        assert np.array_equal(getattr(sim.control, name), getattr(run.sim.control, name))
    other = pp.Simulator(pp.SheetModel(pp.patterns.rectangle(1, 1, 3, 3)))
    with pytest.raises(PaperpbdError, match="belongs to a different pattern"):
        other.load(tmp_path / "state.npz")
    (tmp_path / "junk.npz").write_text("junk")
    with pytest.raises(PaperpbdError, match="not a paperpbd state file"):
        other.load(tmp_path / "junk.npz")


def _big_scene(tmp_path):
    """A 201 x 51 strip (10k vertices, a ~1 MB .vtu) grabbed and not moved: no frames, so
    the time goes into writing."""
    raw = {"pattern": {"generator": "rectangle", "width": 1, "height": 0.25, "nx": 200,
                       "ny": 50},
           "steps": [{"grab": [{"near": [0, 0.125]}]}]}
    path = tmp_path / "big.json"
    path.write_text(json.dumps(raw))
    return path


#: the child's meshio.write: write the real file aside, copy its first half into the
#: destination, tell the parent (a marker file) and wait there: a kill lands mid-write.
#: The child takes Ctrl-C as a terminal gives it: a suite run as a background job of a
#: shell without job control starts its children with SIGINT ignored, and Python keeps
#: that (the SIGINT case then timed out: nothing interrupted the wait)
HALF_WRITER = """
import signal, sys, time, shutil, pathlib, meshio
signal.signal(signal.SIGINT, signal.default_int_handler)
real = meshio.write
def half_write(path, mesh, *a, **k):
    path = pathlib.Path(path)
    full = path.with_name("full-" + path.name)
    real(full, mesh, *a, **k)
    data = full.read_bytes()
    full.unlink()
    with open(path, "wb") as f:
        f.write(data[: len(data) // 2])
        f.flush()
        pathlib.Path(sys.argv[1]).write_text(str(len(data)))
        time.sleep(60)
        f.write(data[len(data) // 2:])
meshio.write = half_write
from paperpbd.cli.main import main
raise SystemExit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_interrupted_run_leaves_the_old_output(tmp_path, sig):
    """Ctrl-C or a kill while the mesh is half written: the previous result is intact and
    no metrics appear (the metrics are written after the mesh and moved with it)."""
    scene = _big_scene(tmp_path)
    out = tmp_path / "out.vtu"
    out.write_text("old result")
    marker = tmp_path / "marker"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.Popen([sys.executable, "-c", HALF_WRITER, str(marker), "run", str(scene),
                             "-o", str(out), "--metrics", str(tmp_path / "m.json")],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not marker.exists():  # the child is inside the write, half the bytes on disk
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.02)
    # 10k vertices make ~260 kB of compressed VTU: many write buffers, half of them on disk
    assert int(marker.read_text()) > 200_000
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert out.read_text() == "old result"
    assert not (tmp_path / "m.json").exists()
    if sig == signal.SIGINT:
        assert "Traceback" not in err and "interrupted" in err
        # the staged half file went with the staging folder
        assert sorted(os.listdir(tmp_path)) == ["big.json", "marker", "out.vtu"]


def test_interrupt_inside_the_write_in_process(tmp_path, monkeypatch, capsys):
    """The same in process: the writer raises KeyboardInterrupt with half the file written."""
    import meshio

    from paperpbd.cli.main import main

    scene = _big_scene(tmp_path)
    out = tmp_path / "out.vtu"
    out.write_text("old result")
    real = meshio.write
    sizes = []

    def half_write(path, mesh, *a, **k):
        real(path, mesh, *a, **k)
        data = Path(path).read_bytes()
        Path(path).write_bytes(data[: len(data) // 2])
        sizes.append(len(data))
        raise KeyboardInterrupt

    monkeypatch.setattr(meshio, "write", half_write)
    assert main(["run", str(scene), "-o", str(out), "--metrics", str(tmp_path / "m.json"),
                 "-q"]) == 130
    assert sizes and sizes[0] > 200_000  # ~260 kB: a large output, half of it on disk
    assert out.read_text() == "old result"
    assert sorted(os.listdir(tmp_path)) == ["big.json", "out.vtu"]
    assert "interrupted" in capsys.readouterr().err

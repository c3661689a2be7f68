import json
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

import paperpbd as pp
from paperpbd.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
SCENE = {"pattern": "strip.obj", "solver": {"method": "newton", "iterations": 30},
         "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                   {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.6, 0.125, 0.3],
                             "frames": 10}},
                   {"solve": {"tolerance": 1e-6, "max_iterations": 100}}]}


@pytest.fixture
def scene_dir(tmp_path):
    # UVs that are not the normalised rest, so that the round trip is a real check
    p = pp.patterns.rectangle(1, 0.25, 20, 4)
    uv = np.column_stack([p.rest[:, 0] ** 2, 0.1 + 0.5 * p.rest[:, 1]])
    p = pp.Pattern.from_arrays(p.rest, p.triangles, uv)
    pp.write_mesh(tmp_path / "strip.obj", p, pp.SheetModel(p).flat_positions())
    (tmp_path / "scene.json").write_text(json.dumps(SCENE))
    return tmp_path


def test_run_writes_mesh_and_metrics_and_round_trips(scene_dir, capsys):
    out, met = scene_dir / "out" / "final.vtu", scene_dir / "m.json"
    assert main(["run", str(scene_dir / "scene.json"), "-o", str(out), "--metrics", str(met)]) == 0
    metrics = json.loads(met.read_text())
    for key in ("vertices", "triangles", "max_strain", "rms_strain", "max_residual",
                "iterations", "wall_time"):
        assert key in metrics
    assert metrics["max_strain"] < 1e-6 and metrics["max_residual"] < 1e-6
    mesh = meshio.read(out)
    pattern = pp.load_pattern(scene_dir / "strip.obj")
    assert np.array_equal(mesh.point_data["rest"], pattern.rest)
    assert np.array_equal(mesh.point_data["uv"], pattern.uv)
    # the result reloads as the same pattern (rest from point data, not the bent points)
    again = pp.load_pattern(out)
    assert np.array_equal(again.rest, pattern.rest) and np.array_equal(again.uv, pattern.uv)
    assert np.array_equal(again.triangles, pattern.triangles)
    assert np.ptp(mesh.points[:, 2]) > 0.1
    assert "max strain" in capsys.readouterr().out


def test_run_says_which_grabs_the_paper_holds_short_of_their_targets(scene_dir, capsys):
    """A drag past what the paper allows (the strip is 1 long, its ends asked 1.2
    apart) leaves a grab residual; run names the grabbed vertices held short, once (a
    solve that could not converge for it already says so)."""
    taut = {**SCENE, "steps": [SCENE["steps"][0],
                               {"drag": {"vertex": {"near": [1, 0.125]},
                                         "to": [1.2, 0.125, 0.0], "frames": 5}}]}
    (scene_dir / "taut.json").write_text(json.dumps(taut))
    met = scene_dir / "m.json"
    assert main(["run", str(scene_dir / "taut.json"), "--metrics", str(met)]) == 0
    out = capsys.readouterr().out
    metrics = json.loads(met.read_text())
    assert metrics["max_residual"] > 0.05 and len(metrics["taut_grabs"]) == 2
    assert out.count("farther apart than the paper between them allows") == 1
    assert f"the grabbed vertices {metrics['taut_grabs']} are held short" in out
    (scene_dir / "taut.json").write_text(json.dumps({**taut, "steps": [
        *taut["steps"], {"solve": {"tolerance": 1e-12, "max_iterations": 5}}]}))
    assert main(["run", str(scene_dir / "taut.json")]) == 0
    out = capsys.readouterr().out
    assert out.count("farther apart than the paper between them allows") == 1
    assert "warning: a solve stopped" in out and "held short" not in out
    # within reach: no note
    assert main(["run", str(scene_dir / "scene.json")]) == 0
    assert "held short" not in capsys.readouterr().out


def test_obj_output_keeps_uv(scene_dir):
    out = scene_dir / "final.obj"
    assert main(["run", str(scene_dir / "scene.json"), "-o", str(out), "-q"]) == 0
    again = pp.load_pattern(scene_dir / "strip.obj")
    mesh = meshio.read(out)
    assert np.allclose(mesh.point_data["obj:vt"], again.uv, rtol=0, atol=1e-15)


def test_info(scene_dir, capsys):
    assert main(["info", str(scene_dir / "strip.obj")]) == 0
    text = capsys.readouterr().out
    assert "vertices: 105, triangles: 160" in text and "pieces: 1; boundary loops: 1" in text
    assert "problems: none" in text


def test_info_reports_slivers(tmp_path, capsys):
    rest = np.array([[0, 0], [1, 0], [0.5, 1e-4], [0.5, 1]])
    p = pp.Pattern.from_arrays(rest, np.array([[0, 1, 2], [0, 2, 3], [2, 1, 3]]))
    pp.write_mesh(tmp_path / "s.vtu", p, pp.SheetModel(p).flat_positions())
    assert main(["info", str(tmp_path / "s.vtu")]) == 0
    assert "sliver triangle(s)" in capsys.readouterr().out


def test_errors_are_one_line_without_traceback(scene_dir):
    bad = scene_dir / "bad.json"
    bad.write_text(json.dumps({**SCENE, "colour": "red"}))
    out = scene_dir / "never.vtu"
    r = subprocess.run([sys.executable, "-m", "paperpbd", "run", str(bad), "-o", str(out)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr
    assert "unknown key 'colour'" in r.stderr and str(bad) in r.stderr
    assert not out.exists()


def test_refuses_to_overwrite_its_input(scene_dir, capsys):
    pattern = scene_dir / "strip.obj"
    before = pattern.read_bytes()
    assert main(["run", str(scene_dir / "scene.json"), "-o", str(pattern)]) == 2
    assert "refusing to overwrite an input file" in capsys.readouterr().err
    assert pattern.read_bytes() == before


def test_unknown_output_format(scene_dir, capsys):
    assert main(["run", str(scene_dir / "scene.json"), "-o", str(scene_dir / "x.abc")]) == 2
    assert "cannot write mesh format '.abc'" in capsys.readouterr().err


def test_help_everywhere():
    for args in (["--help"], ["run", "--help"], ["info", "--help"]):
        r = subprocess.run([sys.executable, "-m", "paperpbd", *args], capture_output=True,
                           text=True, cwd=ROOT)
        assert r.returncode == 0 and "usage:" in r.stdout


def test_a_result_mesh_renders_bent_not_flat(scene_dir):
    from paperpbd.render.offscreen import read_sheet_mesh

    out = scene_dir / "final.vtu"
    assert main(["run", str(scene_dir / "scene.json"), "-o", str(out), "-q"]) == 0
    picture = read_sheet_mesh(out)
    assert np.ptp(picture.positions[:, 2]) > 0.1
    assert np.array_equal(picture.rest, pp.load_pattern(scene_dir / "strip.obj").rest)


def test_run_saves_a_state_that_reloads_exactly(scene_dir):
    state = scene_dir / "final.npz"
    out = scene_dir / "final.vtu"
    assert main(["run", str(scene_dir / "scene.json"), "-o", str(out), "--state", str(state),
                 "-q"]) == 0
    scene = pp.load_scene(scene_dir / "scene.json")
    sim = scene.simulator()
    sim.load(state)
    assert np.array_equal(sim.positions, meshio.read(out).points)
    assert len(sim.control.grabbed) == 2

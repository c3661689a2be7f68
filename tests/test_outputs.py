"""Every output path is checked before any work starts, and outputs are written all
together or not at all: one line on stderr, exit status 2, nothing written, and the
simulation never started (``run_scene`` is replaced by a function that fails the test)."""

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import paperpbd as pp
import paperpbd.cli.run
import paperpbd.scene
from paperpbd.cli.main import main
from paperpbd.cli.outputs import Out, OutputError, Outputs, check_outputs


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A folder with a textured scene, a result mesh and a points CSV; run_scene forbidden."""
    Image.fromarray(np.full((32, 64, 3), 200, np.uint8)).save(tmp_path / "design.png")
    p = pp.patterns.rectangle(1, 0.25, 8, 2)
    pp.write_mesh(tmp_path / "strip.obj", p, pp.SheetModel(p).flat_positions())
    pp.write_mesh(tmp_path / "result.vtu", p, pp.SheetModel(p).flat_positions())
    (tmp_path / "points.csv").write_text("x,y\n2,2\n60,2\n60,30\n2,30\n30,16\n")
    scene = {"pattern": "strip.obj", "texture": "design.png",
             "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                       {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.6, 0.125, 0.3],
                                 "frames": 5}}]}
    (tmp_path / "scene.json").write_text(json.dumps(scene))
    (tmp_path / "afolder").mkdir()

    def forbidden(*a, **k):
        raise AssertionError("the simulation started before the outputs were checked")

    monkeypatch.setattr(paperpbd.scene, "run_scene", forbidden)
    monkeypatch.setattr(paperpbd.cli.run, "run_scene", forbidden)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _tree(folder: Path) -> dict:
    """Every path under ``folder`` with a hash of its bytes (folders: None)."""
    return {str(p.relative_to(folder)): None if p.is_dir() else
            hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*"))}


def _refused(argv, folder, capsys, needle):
    before = _tree(folder)
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    cap = capsys.readouterr()
    assert rc == 2, cap
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], cap.err
    assert cap.out == ""
    assert _tree(folder) == before  # nothing written, nothing removed
    return lines[0]


def test_render_refuses_to_overwrite_the_scenes_texture(work, capsys):
    _refused(["render", "scene.json", "-o", "design.png"], work, capsys, "(the scene's texture)")
    _refused(["render", "scene.json", "-o", "./afolder/../design.png"], work, capsys,
             "refusing to overwrite an input file")


def test_render_refuses_to_overwrite_its_texture_option(work, capsys):
    _refused(["render", "result.vtu", "--texture", "design.png", "-o", "design.png"], work,
             capsys, "(--texture)")


def test_run_refuses_texture_pattern_and_scene(work, capsys):
    for out, what in (("design.png", "texture"), ("strip.obj", "pattern"),
                      ("scene.json", "the scene")):
        _refused(["run", "scene.json", "--metrics", out], work, capsys, what)


def test_mesh_refuses_its_points_csv(work, capsys):
    _refused(["mesh", "design.png", "--points", "points.csv", "-o", "m.obj",
              "--preview", "points.csv"], work, capsys, "(--points)")


@pytest.mark.parametrize("argv", [
    ["run", "scene.json", "-o", "scene.json/x.vtu"],
    ["run", "scene.json", "--metrics", "scene.json/deeper/m.json"],
    ["render", "scene.json", "-o", "scene.json/x.png"],
    ["mesh", "design.png", "-o", "scene.json/x.obj"],
    ["interactive", "scene.json", "--offscreen", "--gif", "scene.json/x.gif"],
    ["interactive", "scene.json", "--offscreen", "--screenshots", "scene.json/shots"],
])
def test_parent_is_a_file(work, capsys, argv):
    _refused(argv, work, capsys, "is a file, so it cannot hold a folder")


def test_metrics_is_a_folder_writes_no_mesh_either(work, capsys):
    _refused(["run", "scene.json", "-o", "out.vtu", "--metrics", "afolder"], work, capsys,
             "--metrics afolder: is an existing folder")
    assert not (work / "out.vtu").exists()


def test_two_outputs_with_one_name(work, capsys):
    _refused(["run", "scene.json", "-o", "x.vtu", "--metrics", "x.vtu"], work, capsys,
             "the same file as -o")


def test_unwritable_location(work, capsys):
    locked = work / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        target = locked / "sub" / "x.vtu"
        if os.access(locked, os.W_OK):
            # root ignores permission bits (the tests run as root in CI), so take a folder
            # no one can create files in: /proc refuses new entries whoever asks
            target = Path("/proc/paperpbd-test/x.vtu")
        _refused(["run", "scene.json", "-o", str(target)], work, capsys, "cannot write in")
        assert not target.exists()
    finally:
        locked.chmod(0o700)


@pytest.mark.parametrize("argv", [
    ["run", "scene.json", "--iterations", "-5"],
    ["run", "scene.json", "--iterations", "0"],
    ["run", "scene.json", "--iterations", "two"],
    ["interactive", "scene.json", "--offscreen", "--every", "0"],
    ["interactive", "scene.json", "--offscreen", "--fps", "0"],
    ["interactive", "scene.json", "--offscreen", "--fps", "nan"],
    ["interactive", "scene.json", "--offscreen", "--gif-width", "-3"],
    ["interactive", "scene.json", "--offscreen", "--iterations", "-1"],
    ["render", "scene.json", "-o", "x.png", "--size", "0x0"],
    ["mesh", "design.png", "-o", "m.obj", "--spacing", "0"],
    ["mesh", "design.png", "-o", "m.obj", "--width", "-1"],
    ["mesh", "design.png", "-o", "m.obj", "--tolerance", "-2"],
])
def test_bad_numbers_are_one_line(work, capsys, argv):
    line = _refused(argv, work, capsys, "error: argument")
    assert argv[-1] in line  # the value at fault is named


def test_outputs_are_all_or_nothing(work, capsys, monkeypatch):
    """The metrics writer fails after the mesh and the state were written: neither appears,
    the previous mesh stays as it was, and no staged file is left behind."""
    monkeypatch.undo()  # this one runs the scene
    monkeypatch.chdir(work)
    (work / "out.vtu").write_bytes(b"the previous result")
    calls = []

    def failing_write(path, write):
        calls.append(path)
        raise KeyboardInterrupt  # Ctrl-C while the metrics are written

    monkeypatch.setattr(paperpbd.cli.run, "atomic_write", failing_write)
    before = _tree(work)
    assert main(["run", "scene.json", "-o", "out.vtu", "--state", "s.npz",
                 "--metrics", "m.json", "-q"]) == 130
    assert calls and calls[0].name == "m.json"
    assert _tree(work) == before
    assert "nothing was written" in capsys.readouterr().err


def test_outputs_commit_renames_every_staged_file(tmp_path):
    with Outputs() as outs:
        outs.path(tmp_path / "a" / "x.txt").write_text("x")
        shots = outs.folder(tmp_path / "shots")
        (shots / "frame_0.png").write_text("0")
        assert not (tmp_path / "a" / "x.txt").exists()  # staged, not yet in place
    assert (tmp_path / "a" / "x.txt").read_text() == "x"
    assert (tmp_path / "shots" / "frame_0.png").read_text() == "0"
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "frame_0.png", "shots", "x.txt"]
    with pytest.raises(RuntimeError), Outputs() as outs:
        outs.path(tmp_path / "new" / "y.txt").write_text("y")
        raise RuntimeError
    assert not (tmp_path / "new").exists()  # the folder made for staging is gone too


def test_outputs_write_through_links_and_pipes(tmp_path):
    """A symbolic link keeps its link and its target gets the file; a named pipe (as
    /dev/stdout or /dev/full would be) is written to, not replaced by a file."""
    import stat
    import threading

    (tmp_path / "real.json").write_text("old")
    (tmp_path / "link.json").symlink_to(tmp_path / "real.json")
    (tmp_path / "dangling.json").symlink_to(tmp_path / "made.json")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()), daemon=True)
    reader.start()
    with Outputs() as outs:
        outs.path(tmp_path / "link.json").write_text("new")
        outs.path(tmp_path / "dangling.json").write_text("made")
        outs.path(fifo).write_text("through the pipe")
    reader.join(timeout=10)
    assert (tmp_path / "link.json").is_symlink() and (tmp_path / "real.json").read_text() == "new"
    assert (tmp_path / "dangling.json").is_symlink()
    assert (tmp_path / "made.json").read_text() == "made"
    assert stat.S_ISFIFO(os.stat(fifo).st_mode) and got == ["through the pipe"]


def test_a_write_error_is_one_line(tmp_path, capsys, monkeypatch):
    """An output that fails as it is written (no space left on a device) is an error
    naming the file, not a traceback."""
    import errno

    def full(staged, final):  # what place() raises writing to /dev/full
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(final))

    monkeypatch.setattr(paperpbd.cli.outputs, "place", full)
    scene = {"pattern": {"generator": "rectangle", "width": 1, "height": 0.25, "nx": 4,
                         "ny": 1}, "steps": [{"solve": {}}]}
    (tmp_path / "s.json").write_text(json.dumps(scene))
    assert main(["run", str(tmp_path / "s.json"), "-o", str(tmp_path / "o.vtu"), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"paperpbd: error: {tmp_path / 'o.vtu'}: No space left on device"]


def test_mesh_keeps_a_png_beside_its_output_that_is_not_its_own(tmp_path, capsys):
    """``mesh net.svg -o net.obj`` writes net.mtl and net.png beside the OBJ: a net.png
    that is not that OBJ's texture from an earlier run is the user's, and is left
    alone; the command's own files from an earlier run are replaced."""
    import shutil

    svg = tmp_path / "net.svg"
    assets = Path(__file__).resolve().parents[1] / "assets"
    shutil.copy(assets / "patterns" / "paper_strip.svg", svg)
    (tmp_path / "net.png").write_bytes(b"the user's picture")
    assert main(["mesh", str(svg), "-o", str(tmp_path / "net.obj"), "-q"]) == 2
    assert "net.png: exists and is not net.obj's own" in capsys.readouterr().err
    assert (tmp_path / "net.png").read_bytes() == b"the user's picture"
    assert not (tmp_path / "net.obj").exists()
    (tmp_path / "net.png").unlink()
    for _ in range(2):  # a second run replaces the first run's files
        assert main(["mesh", str(svg), "-o", str(tmp_path / "net.obj"), "-q"]) == 0
    assert (tmp_path / "net.png").read_bytes()[:4] == b"\x89PNG"


def test_unfold_refuses_one_file_for_the_net_and_its_scene(tmp_path, capsys):
    """``unfold -o n.obj --scene n.obj`` would write the scene over the net."""
    assets = Path(__file__).resolve().parents[1] / "assets"
    out = tmp_path / "n.obj"
    assert main(["unfold", str(assets / "models" / "cube.obj"), "-o", str(out),
                 "--scene", str(out)]) == 2
    assert "--scene" in capsys.readouterr().err and not out.exists()


def test_check_outputs_names_the_option(tmp_path):
    (tmp_path / "in.png").write_bytes(b"")
    with pytest.raises(OutputError, match=r"^--gif .*in\.png: refusing .*\(the image\)$"):
        check_outputs([Out("--gif", tmp_path / "in.png")], [("the image", tmp_path / "in.png")])
    check_outputs([Out("-o", tmp_path / "new" / "deeper" / "x.vtu")], [])  # made on write
    assert list(tmp_path.iterdir()) == [tmp_path / "in.png"]  # the probe left nothing


def test_interrupted_playback_leaves_no_screenshots(work, capsys, monkeypatch):
    """Ctrl-C while the GIF is written, after every screenshot was: no screenshot folder
    appears, the previous GIF stays (the old message 'nothing was written' is now true)."""
    from paperpbd.render import offscreen

    monkeypatch.undo()
    monkeypatch.chdir(work)
    (work / "old.gif").write_bytes(b"the previous clip")

    def interrupted(self, hold_last_s=1.0):
        # all staged: frame 0 (flat) and the 5 drag frames
        assert len(list(self.path.parent.glob("shots/frame_*.png"))) == 6
        raise KeyboardInterrupt

    monkeypatch.setattr(offscreen.GifWriter, "close", interrupted)
    before = _tree(work)
    assert main(["interactive", "scene.json", "--offscreen", "--screenshots", "shots",
                 "--gif", "old.gif", "--size", "64x48", "--multi-samples", "0", "-q"]) == 130
    assert _tree(work) == before
    assert "nothing was written" in capsys.readouterr().err

"""Bad input found by a probe of every command (2026-12-25): each is one line naming
the problem and where it is, status 2, no traceback, and never a run without end."""

import json
from pathlib import Path

import meshio
import numpy as np
import pytest
from PIL import Image

import paperpbd as pp
from paperpbd.cli.main import main

SQUARE = '<path stroke="#000000" fill="none" d="M10,10 L90,10 L90,90 L10,90 Z"/>'


def _svg(viewbox: str) -> str:
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" '
            f'viewBox="{viewbox}">{SQUARE}</svg>')


@pytest.fixture
def files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    p = pp.patterns.rectangle(1, 0.25, 8, 2)
    x = pp.SheetModel(p).flat_positions()
    pp.write_mesh(tmp_path / "strip.obj", p, x)
    Path("zero_viewbox.svg").write_text(_svg("0 0 0 0"))
    Path("nan_viewbox.svg").write_text(_svg("0 0 NaN 100"))
    Path("square.svg").write_text(_svg("0 0 100 100"))
    quads = meshio.Mesh(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                                  [1, 0, 1], [1, 1, 1.0]]),  # folded: not a flat pattern
                        [("quad", np.array([[0, 1, 2, 3], [1, 4, 5, 2]]))])
    meshio.write("quads.obj", quads)
    n = p.n_vertices
    for name, data in (("rest_1d.vtu", {"rest": p.rest[:, 0]}),
                       ("inf.vtu", {"rest": p.rest})):
        pts = x.copy()
        if name == "inf.vtu":
            pts[5, 0] = np.inf
        meshio.write(name, meshio.Mesh(pts, [("triangle", p.triangles)], point_data=data))
    assert n > 5
    Image.fromarray(np.full((64, 64, 3), 255, np.uint8)).save("white.png")
    img = np.full((64, 64, 3), 255, np.uint8)
    img[16:48, 16:48] = 40
    Image.fromarray(img).save("square.png")
    grab = {"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]}
    scenes = {
        "snap.json": {"pattern": {"file": "square.svg", "snap": 1e9}, "steps": []},
        "slit.json": {"pattern": {"generator": "slit_rectangle",
                                  "slits": [[float("nan"), 0.3, 0.5]]}, "steps": []},
        "huge_rect.json": {"pattern": {"generator": "rectangle", "nx": 100000,
                                       "ny": 100000}, "steps": []},
        "rings.json": {"pattern": "strip.obj", "steps": [grab, {"cone": {
            "a": {"near": [0, 0.125]}, "b": {"near": [1, 0.125]},
            "region": {"around": 0, "rings": 10 ** 9}}}]},
        "frames.json": {"pattern": "strip.obj", "steps": [grab, {"drag": {
            "vertex": {"near": [1, 0.125]}, "to": [0.5, 0.1, 0.3], "frames": 10 ** 12}}]},
    }
    Path("neg_width.svg").write_text(_svg("0 0 100 100").replace('width="100mm"',
                                                                  'width="-100mm"'))
    fold = {"file_spec": 1.1, "frame_classes": ["creasePattern"],
            "vertices_coords": [[0, 0], [1, 0], [1, 1], [0, 1]],
            "edges_vertices": [[0, 1], [1, 2], [2, 3], [3, 0], [3, 1]],
            "edges_assignment": ["B", "B", "B", "B", "V"],
            "faces_vertices": [[0, 1, 3], [1, 2, 3]]}
    for name, angle in (("angle_720.fold", 720), ("angle_text.fold", "180")):
        Path(name).write_text(json.dumps({**fold, "edges_foldAngle": [0, 0, 0, 0, angle]}))
    Path("unit.fold").write_text(json.dumps({**fold, "frame_unit": "parsec"}))
    Path("text_coord.fold").write_text(json.dumps(
        {**fold, "vertices_coords": [[0, 0], [1, 0], [1, "1"], [0, 1]]}))
    Path("float_face.fold").write_text(json.dumps(
        {**fold, "faces_vertices": [[0, 1, 3.5], [1, 2, 3]]}))
    pp.write_mesh(tmp_path / "marked.obj", p, x)
    Path("marked.marks.json").write_text(json.dumps(
        {"paperpbd_marks": 1, "vertices": p.n_vertices, "creases": 5}))
    Path("crease.svg").write_text(_svg("0 0 100 100").replace(
        "</svg>", '<path stroke="#ff0000" fill="none" d="M10,50 L90,50"/></svg>'))
    scenes.update({
        "fold_far.json": {"pattern": "crease.svg", "steps": [
            {"fold": {"creases": {"near": [500, 500]}, "fraction": 0.5, "frames": 2}}]},
        "tolerance.json": {"pattern": {"file": "square.svg", "tolerance": -1}, "steps": []},
        "flat_faces.json": {"pattern": {"file": "square.svg", "flat_faces": "yes"},
                            "steps": []},
        "style.json": {"pattern": {"file": "square.svg", "convention": "net",
                                   "mountain": "zigzag"}, "steps": []},
        "apex.json": {"pattern": "strip.obj", "steps": [grab, {"cone": {
            "a": {"near": [0, 0.125]}, "b": {"near": [1, 0.125]},
            "apex": {"near": [0, 0.125]}}}]},
        "path.json": {"pattern": "strip.obj", "steps": [{"grab": {"path": [0]}}]},
        "far.json": {"pattern": "square.svg", "steps": [
            {"grab": [{"near": [10, 10]}]},
            {"drag": {"vertex": {"near": [10, 10]}, "to": [1e300, 0, 0], "frames": 2}}]},
    })
    for name, scene in scenes.items():
        Path(name).write_text(json.dumps(scene))
    for name, t in (("rotate.svg", "rotate(abc)"), ("nan_matrix.svg", "matrix(1 0 0 NaN 0 0)")):
        Path(name).write_text(_svg("0 0 100 100").replace(SQUARE, f'<g transform="{t}">'
                                                          f'{SQUARE}</g>'))
    Path("bad_d.svg").write_text(_svg("0 0 100 100").replace(
        "</svg>", '<path stroke="#ff0000" fill="none" d="M10,10 Q X Y"/></svg>'))
    Path("huge.obj").write_text("v 0 0 0\nv 1e300 0 0\nv 0 1 0\nf 1 2 3\n")
    Path("no_mtl.obj").write_text("mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    Path("cut.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                               "property float y\nproperty float z\nelement face 1\n"
                               "property list uchar int vertex_indices\nend_header\n"
                               "0 0 0\n1 0\n")
    return tmp_path


@pytest.mark.parametrize("argv, says", [
    (["info", "zero_viewbox.svg"], "zero_viewbox.svg: the <svg> viewBox '0 0 0 0'"),
    (["info", "nan_viewbox.svg"], "nan_viewbox.svg: the <svg> viewBox '0 0 NaN 100'"),
    (["run", "snap.json", "-o", "o.vtu"], "snap must be a distance"),
    (["run", "slit.json", "-o", "o.vtu"], "slit 0 must be three finite numbers"),
    (["run", "huge_rect.json", "-o", "o.vtu"], "nx=100000, ny=100000: 1e+10 cells"),
    (["run", "rings.json", "-o", "o.vtu"], "steps[1].cone.region.rings: expected an integer"),
    (["run", "frames.json", "-o", "o.vtu"], "steps[1].drag.frames: expected an integer <="),
    (["render", "quads.obj", "-o", "r.png"], "quads.obj: no triangles to render"),
    (["render", "rest_1d.vtu", "-o", "r.png"], "point data 'rest' have shape"),
    (["render", "inf.vtu", "-o", "r.png"], "inf.vtu: its positions of vertex 5 are not finite"),
    (["render", "strip.obj", "-o", "r.png", "--size", "100000x100000"], "each 16 to"),
    (["render", "strip.obj", "-o", "r.png", "--direction", "nan,0,1"], "finite non-zero"),
    (["bench", "--quick", "--out", "strip.obj"], "--out strip.obj: is a file"),
    (["bench", "--quick", "--methods", "nope"], "--methods: unknown nope"),
    (["mesh", "square.png", "--spacing", "0.001", "-o", "m.obj"], "give a larger --spacing"),
    (["info", "neg_width.svg"], "the document width '-100mm' must be above 0"),
    (["info", "angle_720.fold"], "FOLD edge 4 has foldAngle 720; expected a number"),
    (["info", "angle_text.fold"], "FOLD edge 4 has foldAngle '180'"),
    (["run", "fold_far.json", "-o", "o.vtu"], "steps[0].fold.creases: no crease line near"),
    (["run", "tolerance.json", "-o", "o.vtu"], "tolerance must be a distance > 0"),
    (["run", "flat_faces.json", "-o", "o.vtu"], "flat_faces must be true or false"),
    (["run", "style.json", "-o", "o.vtu"], "mountain style 'zigzag' is neither"),
    (["run", "far.json", "-o", "o.vtu"], "steps[1].drag.to: [1e+300, 0.0, 0.0] is more than"),
    (["info", "marked.obj"], "marked.marks.json: creases must be a list, got int"),
    (["info", "unit.fold"], "frame_unit 'parsec' is not a FOLD unit"),
    (["info", "text_coord.fold"], "vertex 2 has a coordinate that is not a number"),
    (["info", "float_face.fold"], "FOLD face 0 is not a list of vertex indices"),
    (["mesh", "square.png", "--width", "10parsec", "-o", "m.obj"], "unknown unit 'parsec'"),
    (["info", "rotate.svg"], "rotate.svg: <g> #1: unreadable transform 'rotate(abc)'"),
    (["info", "nan_matrix.svg"], "<g> #1: unreadable transform 'matrix(1 0 0 NaN 0 0)'"),
    (["info", "bad_d.svg"], "bad_d.svg: <path> #2: unreadable path data 'M10,10 Q X Y'"),
    (["info", "huge.obj"], "huge.obj: vertex 1 has a coordinate beyond 1e+100"),
    (["info", "no_mtl.obj"], "no_mtl.obj:1: material library gone.mtl not found"),
    (["info", "cut.ply"], "cut.ply: cannot read mesh (Some errors were detected ! Line #2"),
    (["unfold", "cut.ply", "-o", "n.obj"], "cut.ply: cannot read mesh"),
    (["bench", "--quick", "--relax-cap", "inf"], "--relax-cap must be a finite number"),
    # the step named once, not its prefix twice ("cone: cone: ...", "steps[0].grab: x.json:
    # steps[0].grab.path: ...")
    (["run", "apex.json", "-o", "o.vtu"], "apex.json: steps[1].cone: the apex 9 is a constraint"),
    (["run", "path.json", "-o", "o.vtu"],
     "path.json: steps[0].grab.path: expected at least 2 item(s)"),
])
def test_bad_input_is_one_line(files, capsys, argv, says):
    before = {p.name: p.read_bytes() for p in files.iterdir() if p.is_file()}
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert says in err and "\n" not in err, err
    after = {p.name: p.read_bytes() for p in files.iterdir() if p.is_file()}
    assert after == before  # nothing written, nothing changed


def test_an_unreadable_opacity_is_a_problem_info_names(files, capsys):
    """SVG readers take an unreadable opacity as 1 and clamp one outside 0..1; here it
    is a fold angle, so info says which element and what was taken."""
    Path("op.svg").write_text(_svg("0 0 100 100").replace("</svg>", (
        '<path stroke="#ff0000" stroke-opacity="-1" fill="none" d="M10,50 L90,50"/>'
        '<path stroke="#0000ff" stroke-opacity="abc" fill="none" d="M50,10 L50,50"/></svg>')))
    assert main(["info", "op.svg"]) == 0
    out = capsys.readouterr().out
    assert "<path> #2: stroke-opacity '-1' is not a number in 0..1 (taken as 0" in out
    assert "<path> #3: stroke-opacity 'abc' is not a number in 0..1 (taken as 1" in out


def test_run_warns_when_the_sheet_ends_stretched_with_no_solve(files, capsys):
    """A scene whose last frames leave the paper stretched by percents, and no solve
    step to say why, ends with a warning (the same fold with a solve names its crease)."""
    from paperpbd.cli import run

    Path("crossing.svg").write_text(_svg("0 0 100 100").replace("</svg>", (
        '<path stroke="#ff0000" fill="none" d="M10,50 L90,50"/>'
        '<path stroke="#0000ff" fill="none" d="M50,10 L50,90"/></svg>')))
    scene = {"pattern": "crossing.svg", "steps": [{"grab": [{"near": [20, 20]}]},
             {"fold": {"creases": "all", "fraction": 0.5, "frames": 3}}]}
    Path("cross.json").write_text(json.dumps(scene))
    assert main(["run", "cross.json", "-o", "o.vtu", "--metrics", "m.json"]) == 0
    strain = json.loads(Path("m.json").read_text())["max_strain"]
    out = capsys.readouterr().out
    assert strain > run.STRETCHED and "warning: the sheet ends stretched" in out

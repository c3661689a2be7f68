"""SVG patterns: the shared Origami Simulator files (counts from the XML, parsed here on
its own), a printed net drawn here with known geometry (exact round trip, creases as mesh
edges, glue seams), units, transforms, curves, and bad input one line each."""

import json
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from paperpbd.cli.main import main
from paperpbd.errors import PatternError
from paperpbd.pattern import load_pattern
from paperpbd.pattern.svg import layout_svg, read_svg

DATA = Path(os.environ.get("PAPERPBD_SHARED_DATA",
                           Path(__file__).resolve().parents[1].parent / "shared" / "data"))
SVG_DIR = DATA / "svg"
SVG_FILES = sorted(SVG_DIR.glob("*.svg")) if SVG_DIR.is_dir() else []
needs_data = pytest.mark.skipif(not SVG_DIR.is_dir(), reason=f"{SVG_DIR} is absent")

# Origami Simulator's colours (shared/data/svg/README.md)
COLOURS = {"#000000": "boundary", "#FF0000": "mountain", "#0000FF": "valley",
           "#00FF00": "cut", "#FF00FF": "undriven", "#FFFF00": "facet"}


def count_strokes(path: Path) -> dict[str, int]:
    """Lines per role, from the XML alone: one per <line>, one per subpath (M/m) of a
    <path>, one per <polyline>/<polygon>/<rect>."""
    out = dict.fromkeys(COLOURS.values(), 0)
    for el in ET.parse(path).getroot().iter():
        tag = el.tag.split("}")[-1]
        stroke = (el.get("stroke") or "").upper()
        if stroke not in COLOURS:
            continue
        n = len(re.findall(r"[Mm]", el.get("d", ""))) if tag == "path" else 1
        out[COLOURS[stroke]] += n
    return out


@needs_data
@pytest.mark.parametrize("path", SVG_FILES, ids=lambda p: p.name)
def test_shared_svg_counts(path):
    want = count_strokes(path)
    layout, drawing = layout_svg(path)
    assert drawing.convention == "origami" and drawing.units == "px"
    got = layout.crease_counts()
    # a stub (a crease from a free end to its first junction, at most 2e-3 of the
    # diagonal) is left out with a note: housePopup.svg's one 4.9 px valley line
    stubs = sum("is a stub" in m for m in layout.problems)
    assert stubs == (path.name == "housePopup.svg")
    assert got["mountain"] == want["mountain"]
    assert got["valley"] == want["valley"] - stubs
    assert got["free"] == got["unassigned"] == want["undriven"]
    assert got["facet"] == want["facet"]
    assert len(layout.slit_lines) == want["cut"]
    # every file in the folder is one sheet without holes (README: each is one pattern)
    assert layout.pieces == 1 and layout.holes == 0
    p = layout.pattern
    # crease rows name real mesh edges (final vertex ids)
    mesh_edges = {tuple(sorted(e)) for t in p.triangles.tolist()
                  for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    assert all(tuple(e) in mesh_edges for e in p.creases.edges.tolist())
    assert set(p.creases.assignment.tolist()) <= {"M", "V", "F"}


@needs_data
def test_shared_svg_fold_angle_from_opacity():
    # cubeunwrapping: the red path has opacity 0.5 -> mountain folds of -90 degrees
    p = load_pattern(SVG_DIR / "cubeunwrapping.svg")
    assert np.all(p.creases.assignment == "M")
    assert np.allclose(p.creases.angle, -90.0, rtol=0, atol=1e-12)


@needs_data
def test_shared_svg_coordinates_are_the_files():
    # simpleVertex: outline M2545.941,2362.354 H493 V309.412 ... in a 3456 x 6912 page
    p = load_pattern(SVG_DIR / "simpleVertex.svg")
    for x, y in [(2545.941, 2362.354), (493, 2362.354), (493, 309.412), (2545.941, 309.412)]:
        i, d = p.nearest_vertex([x, 6912 - y])
        assert d == 0.0
    assert p.units == "px"


# ---------------------------------------------------------------------------- a drawn net

# piece A: a 40 x 30 mm rectangle with a glue tab on its right; a square hole and a slit;
# piece B: a triangle.  SVG coordinates, y down, page 200 x 100 mm.
A = [(10, 10), (50, 10), (50, 40), (10, 40)]
TAB = [(50, 10), (58, 16), (58, 34), (50, 40)]
HOLE = [(20, 20), (26, 20), (26, 26), (20, 26)]
SLIT = [(35, 18), (35, 32)]
VALLEY = [(10, 15), (50, 15)]  # across A (clear of the hole and the slit): dashed
MOUNTAIN = [(50, 10), (50, 40)]  # A | tab: dash-dot
B = [(100, 40), (140, 40), (120, 40 - np.sqrt(500.0))]  # sides 40, 30, 30


def _poly(pts, closed=True):
    d = "M" + " L".join(f"{x},{y}" for x, y in pts)
    return d + (" Z" if closed else "")


def net_svg(tmp_path, extra="") -> Path:
    outline_a = _poly([A[0], (50, 10), (58, 16), (58, 34), (50, 40), A[3]])
    text = f"""<svg xmlns="http://www.w3.org/2000/svg" width="200mm" height="100mm"
 viewBox="0 0 200 100">
<path id="pieceA" d="{outline_a}" fill="none" stroke="black"/>
<path id="hole" d="{_poly(HOLE)}" fill="none" stroke="black"/>
<path id="slit" d="{_poly(SLIT, False)}" fill="none" stroke="black"/>
<path id="valley" d="{_poly(VALLEY, False)}" stroke="black" stroke-dasharray="3 2"/>
<path id="mountain" d="{_poly(MOUNTAIN, False)}" stroke="black"
 stroke-dasharray="4 1 1 1"/>
<path id="pieceB" d="{_poly(B)}" fill="none" stroke="black"/>
<text x="30" y="39" font-size="3" text-anchor="middle">7</text>
<text x="13" y="26" font-size="3" text-anchor="middle">5</text>
<text x="120" y="39" font-size="3" text-anchor="middle">7</text>
<text x="112.2" y="31.9" font-size="3" text-anchor="middle">5</text>
{extra}</svg>"""
    path = tmp_path / "net.svg"
    path.write_text(text)
    return path


def flipped(pts):
    return np.array([(x, 100.0 - y) for x, y in pts], np.float64)


def on_segment(p, a, b, tol=1e-9):
    d = b - a
    t = np.clip((p - a) @ d / (d @ d), 0, 1)
    return np.linalg.norm(a + t[:, None] * d - p, axis=1) <= tol


def test_net_round_trip_exact(tmp_path):
    layout, drawing = layout_svg(net_svg(tmp_path), spacing=2.0)
    p = layout.pattern
    assert drawing.convention == "net" and p.units == "mm"
    assert (layout.pieces, layout.holes, len(layout.slit_lines)) == (2, 1, 1)
    c = layout.crease_counts()
    assert (c["mountain"], c["valley"], c["unassigned"]) == (1, 1, 0)
    # every drawn corner is a vertex, to 1e-9 mm
    for pt in flipped(A + TAB + HOLE + SLIT + VALLEY + B):
        assert p.nearest_vertex(pt)[1] <= 1e-9
    # every boundary vertex lies on a drawn outline or slit segment
    outline_a = [A[0], (50, 10), (58, 16), (58, 34), (50, 40), A[3], A[0]]
    drawn = [outline_a, HOLE + [HOLE[0]], SLIT, B + [B[0]]]
    segs = [(a, b) for poly in drawn for a, b in zip(flipped(poly)[:-1], flipped(poly)[1:],
                                                     strict=True)]
    bverts = np.unique(layout.boundary)
    hit = np.zeros(len(bverts), bool)
    for a, b in segs:
        hit |= on_segment(p.rest[bverts], a, b)
    assert hit.all()
    # crease lines are mesh edges exactly: their edges lie on the line and sum to its length
    for name, line, sign in (("valley", VALLEY, 1), ("mountain", MOUNTAIN, -1)):
        k = p.creases.line_names.index(f'<path id="{name}">')
        rows = p.creases.line == k
        e = p.creases.edges[rows]
        a, b = flipped(line)
        assert on_segment(p.rest[e[:, 0]], a, b).all() and on_segment(p.rest[e[:, 1]], a, b).all()
        total = np.linalg.norm(p.rest[e[:, 0]] - p.rest[e[:, 1]], axis=1).sum()
        assert abs(total - np.linalg.norm(b - a)) <= 1e-9
        assert np.all(p.creases.angle[rows] == sign * 180.0)
    # uv: the page maps onto [0, 1]^2
    assert np.allclose(p.uv, p.rest / [200.0, 100.0], rtol=0, atol=1e-12)


def test_net_glue_labels_become_seams(tmp_path):
    layout, _ = layout_svg(net_svg(tmp_path), spacing=2.0)
    p = layout.pattern
    seams = {s.label: s for s in p.seams}
    assert set(seams) == {"5", "7"}
    # each label pairs the outline edge it is printed beside (see net_svg)
    want = {"7": ([(50, 40), (10, 40)], [(100, 40), (140, 40)]),
            "5": ([(10, 10), (10, 40)], [(100, 40), B[2]])}
    directed = {tuple(e) for e in layout.boundary.tolist()}
    for label, (edge_a, edge_b) in want.items():
        s = seams[label]
        for path, edge in ((s.a, edge_a), (s.b, edge_b)):
            ends = p.rest[[path[0], path[-1]]]
            e = flipped(edge)
            assert (np.abs(ends - e).max() <= 1e-9 or np.abs(ends - e[::-1]).max() <= 1e-9)
            assert on_segment(p.rest[path], *e).all() and len(path) >= 2
        # a runs with its piece on the left, b against its own: a[0] meets b[0]
        assert all((u, v) in directed for u, v in zip(s.a[:-1], s.a[1:], strict=True))
        assert all((v, u) in directed for u, v in zip(s.b[:-1], s.b[1:], strict=True))


def test_net_fold_direction_by_colour(tmp_path):
    path = net_svg(tmp_path, extra='<path id="red" d="M10,36 L50,36" stroke="#ff0000" '
                   'stroke-dasharray="2 2"/>')
    layout, _ = layout_svg(path, spacing=2.0, mountain="#ff0000", valley="#000000")
    p = layout.pattern
    k = p.creases.line_names.index('<path id="red">')
    assert set(p.creases.assignment[p.creases.line == k]) == {"M"}
    # the dash-dot mountain fold is drawn in black: by colour it is a valley now
    k = p.creases.line_names.index('<path id="mountain">')
    assert set(p.creases.assignment[p.creases.line == k]) == {"V"}
    # by dash array: "3 2" is the valley, nothing is a mountain; others are unassigned
    layout, _ = layout_svg(path, spacing=2.0, mountain="9 9", valley="3 2")
    cr = layout.pattern.creases
    got = {cr.line_names[k]: set(cr.assignment[cr.line == k]) for k in range(len(cr.line_names))}
    assert got == {'<path id="valley">': {"V"}, '<path id="mountain">': {"U"},
                   '<path id="red">': {"U"}}
    with pytest.raises(PatternError, match=r"style 'wiggly' is neither"):
        layout_svg(path, mountain="wiggly")


def test_user_units_are_not_rescaled(tmp_path):
    path = tmp_path / "u.svg"
    path.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="100" height="50" '
                    'viewBox="0 0 1000 500"><g transform="translate(100,50) rotate(90)">'
                    '<rect x="0" y="0" width="200" height="300" stroke="#000" fill="none"/>'
                    '</g></svg>')
    p = load_pattern(path, spacing=20.0)
    assert p.units == "px"
    # rotate(90): (x, y) -> (-y, x); then translate; then flip y about the 500 page
    for x, y in [(0, 0), (200, 0), (200, 300), (0, 300)]:
        sx, sy = 100 - y, 50 + x
        assert p.nearest_vertex([sx, 500 - sy])[1] <= 1e-9
    assert abs(p.area() - 200 * 300) <= 1e-6


def test_curves_are_flattened_to_the_tolerance(tmp_path):
    path = tmp_path / "c.svg"
    path.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" '
                    'viewBox="0 0 100 100"><circle cx="50" cy="50" r="40" stroke="#000" '
                    'fill="none"/></svg>')
    p = load_pattern(path, spacing=5.0, tolerance=0.01)
    r = np.linalg.norm(p.rest - [50, 50], axis=1)
    assert r.max() <= 40 + 1e-9 and r.max() >= 40 - 1e-9
    # the polygon's area is the circle's within the chord error (2 pi r tol)
    assert abs(p.area() - np.pi * 40 ** 2) <= 2 * np.pi * 40 * 0.01


@pytest.mark.parametrize("body, match", [
    ('<path id="open" d="M0,0 L10,0 L10,10 L0,10" stroke="#000" fill="none"/>',
     r'<path id="open"> does not close'),
    ('<path id="sheet" d="M0,0 H10 V10 H0 Z" stroke="#000" fill="none"/>'
     '<path id="stub" d="M2,5 L5,5" stroke="#f00"/>',
     r'fold line <path id="stub"> ends inside the paper'),
    ('<rect id="r1" x="0" y="0" width="10" height="10" stroke="#000" fill="none"/>'
     '<rect id="r2" x="5" y="5" width="10" height="10" stroke="#000" fill="none"/>',
     r'overlapping pieces: outline <rect id="r1"> crosses outline <rect id="r2">'),
    # one open stroke, three points on a line: Triangle raised "Input must have at least
    # three vertices" or returned nothing, as a traceback
    ('<path d="M0,0 L5,5" stroke="#000"/>', r"the drawing's lines enclose no area"),
    ('<path d="M0,0 L5,5 L10,10 Z" stroke="#000"/>', r"the drawing's lines enclose no area"),
])
def test_bad_drawings_one_line(tmp_path, body, match):
    path = tmp_path / "bad.svg"
    path.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" width="20" height="20">{body}'
                    '</svg>')
    with pytest.raises(PatternError, match=match) as err:
        load_pattern(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)


def test_a_crease_stub_is_left_out_and_a_longer_dangling_end_is_an_error(tmp_path):
    """A crease from a free end to its first junction no longer than 2e-3 of the
    drawing's diagonal (a stub: the drawing program's slip) is left out, with a note
    naming it: it cannot fold, the paper on both its sides being one face.  Here a
    valley stub out of the middle of a mountain line, and a valley line that overshoots
    the mountain line by as little: its part past the mountain line goes, the rest
    stays.  A longer dangling end is still an error."""
    def svg(stub):
        path = tmp_path / "stub.svg"
        path.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm" '
                        f'viewBox="0 0 10 10">{SHEET}'
                        '<path id="m" d="M0,5 L10,5" stroke="#f00"/>'
                        f'<path id="stub" d="M5,5 L5,{5 - stub}" stroke="#00f"/>'
                        '<path id="over" d="M3,10 L3,4.98" stroke="#00f"/></svg>')
        return path

    layout, _ = layout_svg(svg(0.01), spacing=1.0)
    notes = [m for m in layout.problems if "is a stub" in m]
    assert len(notes) == 2
    assert any('<path id="stub"> is a stub of 0.01 with a free end at (5, 5.01)' in m
               for m in notes)
    assert any('<path id="over"> is a stub of 0.02' in m for m in notes)
    p = layout.pattern
    valley = p.creases.edges[p.creases.assignment == "V"]
    y = p.rest[valley.ravel(), 1]  # y up: the drawing's y = 10 - y
    x = p.rest[valley.ravel(), 0]
    assert len(valley) > 0 and np.allclose(x, 3.0) and y.max() <= 5.0 + 1e-12
    with pytest.raises(PatternError, match=r'fold line <path id="stub"> ends inside the paper'):
        layout_svg(svg(0.5), spacing=1.0)


def test_unreadable_svg_and_unknown_units(tmp_path):
    bad = tmp_path / "broken.svg"
    bad.write_text("<svg xmlns='http://www.w3.org/2000/svg'><path d='M0,0")
    with pytest.raises(PatternError, match=r"broken.svg: unreadable SVG"):
        load_pattern(bad)
    units = tmp_path / "units.svg"
    units.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="10furlong" height="5">'
                     '<rect width="4" height="4" stroke="#000"/></svg>')
    with pytest.raises(PatternError, match=r"unknown units 'furlong' in the document width"):
        load_pattern(units)
    with pytest.raises(PatternError, match=r"unknown option\(s\) colour"):
        load_pattern(net_svg(tmp_path), colour="red")


def test_info_json_on_a_net(tmp_path, capsys):
    assert main(["info", str(net_svg(tmp_path)), "--json", "--spacing", "2"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert (d["pieces"], d["holes"], d["slits"], d["seams"]) == (2, 1, 1, 2)
    assert d["creases"] == {"mountain": 1, "valley": 1, "unassigned": 0, "facet": 0,
                            "free": 0}
    assert d["units"] == "mm" and d["problems"] == []
    assert d["size"] == [130.0, 30.0]
    assert d["vertices"] > 0 and d["triangles"] > 0


def test_glue_label_on_edges_of_different_length_is_reported(tmp_path):
    # 9 beside the 18 mm outer edge of the tab and beside B's 40 mm bottom edge
    extra = ('<text x="56" y="26" font-size="3">9</text>'
             '<text x="120" y="37" font-size="3">9</text>')
    layout, _ = layout_svg(net_svg(tmp_path, extra), spacing=2.0)
    assert {s.label for s in layout.pattern.seams} == {"5", "7"}
    assert layout.problems == ["glue label '9': the two edges differ in length (18 and 40 mm; "
                               "no seam made)"]


SHEET = '<path id="sheet" d="M0,0 H10 V10 H0 Z" stroke="#000" fill="none"/>'


@pytest.mark.parametrize("body, words", [
    (SHEET + '<path id="stub" d="M2,5 L5,5" stroke="#f00"/>',
     ['<path id="stub">', "ends inside the paper"]),
    ('<rect id="r1" x="0" y="0" width="10" height="10" stroke="#000" fill="none"/>'
     '<rect id="r2" x="5" y="5" width="10" height="10" stroke="#000" fill="none"/>',
     ["overlapping pieces", '<rect id="r1">', '<rect id="r2">']),
    (SHEET + '<path id="loose" d="M12,0 L18,0 L18,6" stroke="#000" fill="none"/>',
     ['outline <path id="loose"> does not close']),
])
def test_info_lists_problems_by_element(tmp_path, capsys, body, words):
    path = tmp_path / "p.svg"
    path.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" width="20" height="20">{body}'
                    '</svg>')
    assert main(["info", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert any(all(w in s for w in words) for s in d["problems"]), d["problems"]


def test_scene_pattern_object_form(tmp_path):
    from paperpbd.scene import parse_scene

    net_svg(tmp_path)
    scene = parse_scene({"pattern": {"file": "net.svg", "spacing": 2.0}, "steps": []},
                        "s.json", tmp_path)
    assert scene.pattern.units == "mm" and len(scene.pattern.seams) == 2
    from paperpbd.errors import SceneError

    with pytest.raises(SceneError, match=r"unknown option\(s\) spacng"):
        parse_scene({"pattern": {"file": "net.svg", "spacng": 2.0}, "steps": []}, "s.json",
                    tmp_path)


def test_read_svg_keeps_the_flip_reversible(tmp_path):
    d = read_svg(net_svg(tmp_path))
    assert d.flip == 100.0 and d.svg_point(10.0, 90.0) == (10.0, 10.0)


GALLERY = Path(__file__).resolve().parents[1] / "assets" / "gallery"


@pytest.mark.parametrize("path", sorted(GALLERY.glob("*.svg")), ids=lambda p: p.name)
def test_gallery_nets(path):
    """Each gallery net loads clean; seams = labels printed exactly twice, mountain and
    valley lines counted from the XML (dash-dot / dashed, or red / blue)."""
    root = ET.parse(path).getroot()
    texts = [el.text.strip() for el in root.iter() if el.tag.endswith("text")]
    dashes = [el.get("stroke-dasharray", "") for el in root.iter() if el.tag.endswith("path")]
    strokes = [el.get("stroke", "") for el in root.iter() if el.tag.endswith("path")]
    tabs = "cut" if "tabs" in path.name else "keep"
    layout, _ = layout_svg(path, spacing=10.0, tabs=tabs)
    c = layout.crease_counts()
    if tabs == "cut":  # the tabs' folds are cut edges now
        dashes = [d for d, el in zip(dashes, (el for el in root.iter() if el.tag.endswith(
            "path")), strict=True) if not el.get("id", "").startswith("tab")]
    assert all(p.startswith("cut off") for p in layout.problems)
    assert len(layout.pattern.seams) == sum(texts.count(t) == 2 for t in set(texts))
    assert c["mountain"] == dashes.count("4 1 1 1") + strokes.count("#ff0000")
    assert c["valley"] == dashes.count("2 1") + strokes.count("#0000ff")
    for s in layout.pattern.seams:  # glued edges are equally long
        r = layout.pattern.rest
        la = np.linalg.norm(np.diff(r[s.a], axis=0), axis=1).sum()
        lb = np.linalg.norm(np.diff(r[s.b], axis=0), axis=1).sum()
        assert abs(la - lb) <= 1e-9 * la


def test_mesh_command_on_a_drawing_renders_its_texture(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "net.obj"
    assert main(["mesh", str(net_svg(tmp_path)), "-o", str(out), "--spacing", "2"]) == 0
    assert "7 seams" not in capsys.readouterr().out  # the net has 2
    p = load_pattern(out)
    assert p.units == "mm" and p.texture == out.with_suffix(".png")
    img = np.asarray(Image.open(p.texture).convert("L"), float)
    h, w = img.shape

    def pixel(x, y):  # drawing point -> texture pixel, through the pattern's uv rule
        u, v = x / 200.0, y / 100.0
        return img[min(int((1 - v) * h), h - 1), min(int(u * w), w - 1)]

    # the outline is inked all along; the dashed valley (y_svg = 15) has gaps; paper white
    assert all(pixel(x, 90.0) < 100 for x in np.linspace(11, 49, 39))
    valley = [pixel(x, 85.0) for x in np.linspace(11, 49, 400)]
    assert min(valley) < 100 and max(valley) > 200
    assert pixel(30.0, 80.0) > 250


def test_scene_near_points_are_drawing_coordinates(tmp_path):
    """A papercrafter reads a corner off the drawing (mm, y up from the page's bottom edge)
    and grabs it there; the scene plays on the SVG pattern as it is."""
    from paperpbd.scene import parse_scene, run_scene

    net_svg(tmp_path)
    corner = [10.0, 100.0 - 10.0]  # drawn at (10, 10) in the SVG, y down
    raw = {"pattern": {"file": "net.svg", "spacing": 4.0},
           "steps": [{"grab": [{"near": corner}, {"near": [10.0, 60.0]}]},
                     {"drag": {"vertex": {"near": corner}, "to": [10.0, 90.0, 5.0],
                               "frames": 2}}]}
    scene = parse_scene(raw, "s.json", tmp_path)
    v, d = scene.pattern.nearest_vertex(corner)
    assert d == 0.0 and scene.steps[0][1].vertices[0] == v
    run = run_scene(scene)
    x = run.sim.positions
    # the grab is a stiff constraint, solved to the scene tolerance: near its target
    assert np.isfinite(x).all() and abs(x[v, 2] - 5.0) <= 0.1


@pytest.mark.parametrize("name, tabs", [("cube_net.svg", "keep"), ("cube_net_tabs.svg", "cut")])
def test_cube_net_seams_meet_on_the_folded_cube(name, tabs):
    """Fold the gallery's cube net by hand (each face's isometry onto the cube, mountain
    folds away from the printed side) and check every seam: its two paths lie on the same
    cube edge, a[0] meets b[0] and a[-1] meets b[-1].  The net with glue tabs, its tabs
    cut off, gives the same seams (each tab's fold is the edge its seam zips)."""
    layout, drawing = layout_svg(GALLERY / name, spacing=8.0, tabs=tabs)
    if tabs == "cut":
        assert layout.problems == ["cut off 7 glue tab(s): their fold lines are outline now"]
        assert abs(layout.pattern.area() - 6 * 40.0 ** 2) <= 1e-9
        assert layout.crease_counts()["mountain"] == 5
    p = layout.pattern
    s, m = 40.0, 10.0
    # SVG coordinates relative to the centre face C = cell (1, 1), x right, y down
    cells = {(1, 0): lambda x, y: (x, 0.0, y),                 # A, above C
             (0, 1): lambda x, y: (0.0, y, x),                 # B, left of C
             (1, 1): lambda x, y: (x, y, 0.0),                 # C
             (2, 1): lambda x, y: (s, y, -(x - s)),            # D, right of C
             (3, 1): lambda x, y: (3 * s - x, y, -s),          # E, right of D
             (1, 2): lambda x, y: (x, s, -(y - s))}            # F, below C

    def local(v):
        x, y = drawing.svg_point(*p.rest[v])
        return x - m - s, y - m - s

    def fold(path):
        """3D points of a seam path, each through the face its edge belongs to."""
        pts = np.array([local(v) for v in path])
        mid = pts.mean(axis=0)
        d = pts[-1] - pts[0]
        n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
        for side in (n, -n):
            q = mid + 0.25 * s * side
            cell = (int(np.floor(q[0] / s)) + 1, int(np.floor(q[1] / s)) + 1)
            if cell in cells:
                return np.array([cells[cell](x, y) for x, y in pts])
        raise AssertionError("seam path on no face")

    assert len(p.seams) == 7
    for seam in p.seams:
        a, b = fold(seam.a), fold(seam.b)
        assert np.abs(a[0] - b[0]).max() <= 1e-9 and np.abs(a[-1] - b[-1]).max() <= 1e-9
        # every point of each path lies on the common cube edge
        e0, e1 = a[0], a[-1]
        for q in np.vstack([a, b]):
            t = np.clip((q - e0) @ (e1 - e0) / ((e1 - e0) @ (e1 - e0)), 0, 1)
            assert np.linalg.norm(e0 + t * (e1 - e0) - q) <= 1e-9


def test_use_defs_hidden_and_tspan(tmp_path):
    path = tmp_path / "d.svg"
    path.write_text('''<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink"
 width="100mm" height="100mm" viewBox="0 0 100 100">
<defs><path id="sq" d="M0,0 H40 V40 H0 Z" stroke="#000" fill="none"/></defs>
<use xlink:href="#sq" x="10" y="10"/><use href="#sq" x="55" y="10"/>
<g style="display:none"><path id="hidden" d="M0,0 L100,100" stroke="#000"/></g>
<path id="invisible" d="M0,100 L100,0" stroke="#000" visibility="hidden"/>
<text x="30" y="30" font-size="4"><tspan x="30" y="30">12</tspan></text>
<text x="70" y="30" font-size="4">12</text></svg>''')
    layout, drawing = layout_svg(path, spacing=5.0)
    assert len(drawing.lines) == 2 and [t for t, _ in drawing.labels] == ["12", "12"]
    assert layout.pieces == 2 and layout.problems == [] and len(layout.pattern.seams) == 1
    # exact: the viewBox is the page in mm, so no px factor enters the coordinates
    for x, y in [(10, 10), (50, 50), (55, 10), (95, 50)]:
        assert layout.pattern.nearest_vertex([x, 100 - y])[1] == 0.0


@pytest.mark.parametrize("scene, seams, pieces", [("cube_net_fold.json", 7, 1),
                                                  ("pyramid_fold.json", 5, 2)])
def test_gallery_nets_fold_and_zip_closed(tmp_path, scene, seams, pieces):
    """The whole loop on the gallery's printed nets: fold and glue steps close the model
    (seam gaps under 1e-4 of the 40 mm edge, every fold at its angle)."""
    from paperpbd.scene import load_scene

    assert len(load_scene(GALLERY / scene).pattern.seams) == seams
    out, metrics = tmp_path / "m.vtu", tmp_path / "m.json"
    assert main(["run", str(GALLERY / scene), "-o", str(out), "--metrics", str(metrics)]) == 0
    m = json.loads(metrics.read_text())
    assert m["pieces"] == pieces
    assert m["max_seam_gap"] <= 1e-4 * 40.0
    assert m["max_crease_error_deg"] <= 1e-2
    assert m["max_strain"] <= 1e-5


def test_fold_angle_and_flat_faces_options():
    p = load_pattern(GALLERY / "cube_net.svg", spacing=20.0, fold_angle=90, flat_faces=True)
    cr = p.creases
    drawn = [k for k, n in enumerate(cr.line_names) if n.startswith("<path")]
    assert len(drawn) == 5
    on_folds = np.isin(cr.line, drawn)
    assert np.all(cr.angle[on_folds] == -90.0) and np.all(cr.assignment[on_folds] == "M")
    # every other interior mesh edge is held flat
    t = p.triangles.tolist()
    count: dict = {}
    for e in (tuple(sorted(e)) for a, b, c in t for e in ((a, b), (b, c), (c, a))):
        count[e] = count.get(e, 0) + 1
    interior = {e for e, k in count.items() if k == 2}
    flat = {tuple(e) for e in cr.edges[~on_folds].tolist()}
    assert flat == interior - {tuple(e) for e in cr.edges[on_folds].tolist()}
    assert np.all(cr.angle[~on_folds] == 0.0)
    with pytest.raises(PatternError, match=r"fold_angle must be a number of degrees in 0..180"):
        load_pattern(GALLERY / "cube_net.svg", fold_angle=270)


@needs_data
def test_flat_faces_stay_flat_where_no_folded_state_meets_the_targets():
    """brochurefold.svg folded at one fraction: its two mountain lines and five valleys
    cannot all be at 90 degrees at once.  Its faces held flat are hard rows, as stretch
    is, so the fold gives up crease angles and the faces stay flat (with the folds'
    weight they bent 38.8 degrees, the sheet curled, strain 3.0e-3)."""
    import paperpbd as pp
    from paperpbd.constraints.crease import fold_angle
    from paperpbd.scene import parse_scene

    raw = {"pattern": {"file": str(SVG_DIR / "brochurefold.svg"), "flat_faces": True,
                       "spacing": 100.0},
           "steps": [{"grab": [{"near": [1870, 4176]}]},
                     {"fold": {"creases": "all", "fraction": 0.5, "frames": 10}},
                     {"solve": {"tolerance": 1e-6, "max_iterations": 300}}]}
    sim = pp.run_scene(parse_scene(raw, "s.json", SVG_DIR)).sim
    kind = sim.model.row("crease")
    held = kind.target == 0
    assert held.sum() > 1000 and np.isinf(kind.weight[held]).all()
    theta = np.degrees(fold_angle(sim.positions, kind.verts))
    assert np.abs(theta[held]).max() < 0.5  # 0.011
    # the folds did fold: only some give up their angle
    assert np.median(np.abs(theta[~held])) > 45.0
    assert sim.max_strain() < 1e-3  # 2.1e-4


@needs_data
def test_lines_that_meet_at_a_small_angle_are_named_and_a_role_can_be_left_out(capsys):
    """hypar.svg splits every trapezoid between its squares by an undriven (magenta)
    line that meets the squares' sides at 1.2 degrees: the mesh grades down to edges
    of 0.085 px there (11k vertices at spacing 30).  The reader says where, and
    ``colours: {"undriven": null}`` leaves those lines out."""
    path = SVG_DIR / "hypar.svg"
    notes = load_pattern(path).notes
    assert any(re.search(r"meet at 1\.2 degrees at \([\d.]+, [\d.]+\) \(\d+ place\(s\) under "
                         r"5 degrees\): near them the mesh grades down to edges of 0\.0", n)
               and '{"undriven": null}' in n for n in notes), notes
    p = load_pattern(path, colours={"undriven": None})
    assert not any("meet at" in n for n in p.notes)
    assert "F" not in set(p.creases.assignment) and p.n_vertices < 2000  # 1464
    assert np.min(np.linalg.norm(np.diff(p.rest[p.triangles[:, [0, 1]]], axis=1), axis=2)) > 5
    with pytest.raises(PatternError, match=r"colours\.undriven: 'pink-ish' is not a colour"):
        load_pattern(path, colours={"undriven": "pink-ish"})


@needs_data
def test_hypar_folds_into_a_saddle_without_its_undriven_lines():
    """Every line of hypar.svg to half its angle, its undriven lines left out (the paper
    between the squares bends): the hyperbolic paraboloid, its four corners alternately
    up and down by a quarter of the sheet's size; frames stay near paper."""
    import paperpbd as pp
    from paperpbd.scene import parse_scene

    raw = {"pattern": {"file": str(SVG_DIR / "hypar.svg"), "colours": {"undriven": None}},
           "steps": [{"grab": [{"near": [576, 598]}]},
                     {"fold": {"creases": "all", "fraction": 0.5, "frames": 20}},
                     {"solve": {"tolerance": 1e-6, "max_iterations": 300}}]}
    strain = []
    done = pp.run_scene(parse_scene(raw, "s.json", SVG_DIR),
                        lambda sim: strain.append(sim.max_strain()))
    sim = done.sim
    p = sim.sheet.pattern
    corners = [p.nearest_vertex(c)[0] for c in ([144, 166], [1008, 166], [1008, 1030],
                                                 [144, 1030])]
    z = sim.positions[corners, 2] - sim.positions[p.nearest_vertex([576, 598])[0], 2]
    assert np.all(np.abs(z) > 0.2 * sim.sheet.size), z  # 290-305 of 1222
    assert z[0] * z[2] > 0 and z[1] * z[3] > 0 and z[0] * z[1] < 0, z  # a saddle
    assert max(strain) < 5e-2 and sim.max_strain() < 1e-2  # 3.1e-2, 3.6e-3


def test_run_prints_the_patterns_notes_before_it_plays(tmp_path, capsys):
    """A valley line from a corner of the square meets its bottom side at 1.7 degrees:
    ``run`` says where, before the scene plays."""
    (tmp_path / "wedge.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="100px" height="100px" '
        'viewBox="0 0 100 100"><path d="M0,0 H100 V100 H0 Z" fill="none" stroke="#000000"/>'
        '<path d="M0,100 L100,97" fill="none" stroke="#0000FF"/></svg>')
    (tmp_path / "s.json").write_text(json.dumps({
        "pattern": {"file": "wedge.svg", "spacing": 10.0},
        "steps": [{"grab": [{"near": [50, 50]}]}]}))
    assert main(["run", str(tmp_path / "s.json")]) == 0
    out = capsys.readouterr().out
    note = re.search(r"  note: \S*wedge\.svg: lines .+ meet at 1\.7 degrees at \(0, 0\)", out)
    assert note and note.start() < out.index("vertices, 0 frames"), out
    assert main(["run", str(tmp_path / "s.json"), "-q"]) == 0
    assert capsys.readouterr().out == ""

"""Patterns from images: Delaunay of the user's points, cut-out from alpha / background,
automatic points, UVs, OBJ round trip with the texture, the `mesh` command."""

import numpy as np
import pytest
from PIL import Image

import paperpbd as pp
from paperpbd.cli.main import main
from paperpbd.errors import PatternError
from paperpbd.pattern.image import (
    inside_fraction,
    mesh_from_image,
    read_points_csv,
    split_bowties,
    write_textured_obj,
)
from paperpbd.sheet import SheetModel

W = H = 400
# the shape, in pixel coordinates (x right, y down), half-open pixel ranges:
OUTER = (40, 360, 40, 360)  # x0, x1, y0, y1
NOTCH = (160, 240, 40, 160)  # cut into the top edge: a concave notch
HOLE = (220, 300, 220, 300)  # a square hole
DISC = (290.0, 270.0, 40.0)  # (cx, cy, r): a round hole, for the automatic test


def _box(x0, x1, y0, y1):
    yy, xx = np.mgrid[0:H, 0:W]
    return (xx >= x0) & (xx < x1) & (yy >= y0) & (yy < y1)


def _draw(mask, path, alpha=True):
    rgb = np.zeros((H, W, 3), np.uint8)
    yy, xx = np.mgrid[0:H, 0:W]
    rgb[..., 0] = 30 + (xx * 200 // W)  # a gradient design on the shape
    rgb[..., 1] = 180
    rgb[..., 2] = 40 + (yy * 200 // H)
    if alpha:
        a = np.where(mask, 255, 0).astype(np.uint8)
        Image.fromarray(np.dstack([rgb, a])).save(path)
    else:
        rgb[~mask] = 255  # white paper background
        Image.fromarray(rgb).save(path)
    return path


def _square_mask():
    return _box(*OUTER) & ~_box(*NOTCH) & ~_box(*HOLE)


def _disc_mask():
    yy, xx = np.mgrid[0:H, 0:W]
    cx, cy, r = DISC
    disc = (xx + 0.5 - cx) ** 2 + (yy + 0.5 - cy) ** 2 < r * r
    return _box(*OUTER) & ~_box(*NOTCH) & ~disc


SQUARE_AREA = 320 * 320 - 80 * 120 - 80 * 80  # pixels^2
DISC_AREA = 320 * 320 - 80 * 120 - np.pi * DISC[2] ** 2


def _corner_points():
    """The shape's corners (outer, notch, hole) and a few interior points: the user's clicks."""
    x0, x1, y0, y1 = OUTER
    nx0, nx1, _, ny1 = NOTCH
    hx0, hx1, hy0, hy1 = HOLE
    pts = [(x0, y0), (nx0, y0), (nx0, ny1), (nx1, ny1), (nx1, y0), (x1, y0), (x1, y1), (x0, y1),
           (hx0, hy0), (hx1, hy0), (hx1, hy1), (hx0, hy1),
           (100, 100), (300, 100), (100, 300), (200, 340), (340, 200), (100, 200), (200, 190),
           (160, 260)]
    return np.array(pts, float)


def _centroids_px(result):
    """Triangle centroids back in pixel coordinates."""
    p = result.pattern
    c = p.rest[p.triangles].mean(axis=1) / result.scale
    return np.column_stack([c[:, 0], H - c[:, 1]])


def _in_box(c, box):
    x0, x1, y0, y1 = box
    return (c[:, 0] > x0) & (c[:, 0] < x1) & (c[:, 1] > y0) & (c[:, 1] < y1)


@pytest.fixture
def square_png(tmp_path):
    return _draw(_square_mask(), tmp_path / "square.png")


def test_user_points_alpha_removes_notch_and_hole_exactly(square_png):
    r = mesh_from_image(square_png, _corner_points(), width=1.0)
    s = r.scale
    assert s == pytest.approx(1.0 / W)
    # the Delaunay hull covered the notch and the hole; the cut-out removed them
    hull_area = 320 * 320 * s * s
    assert abs(r.pattern.area() - hull_area) > 0.1 * hull_area
    assert r.pattern.area() == pytest.approx(SQUARE_AREA * s * s, rel=1e-9)
    c = _centroids_px(r)
    assert not _in_box(c, NOTCH).any() and not _in_box(c, HOLE).any()
    assert (r.pattern.uv >= 0).all() and (r.pattern.uv <= 1).all()
    # one piece, two boundary loops: the outline (with the notch) and the hole
    sheet = SheetModel(r.pattern)
    assert sheet.n_pieces == 1 and len(sheet.boundary_loops) == 2
    assert r.pattern.texture == square_png


def test_uv_maps_each_vertex_to_its_pixel(square_png):
    r = mesh_from_image(square_png, _corner_points(), width=2.5)
    p = r.pattern
    # rest = pixel * width / W with y up; uv = (x / W, 1 - y / H)
    np.testing.assert_allclose(p.uv[:, 0], p.rest[:, 0] / 2.5, atol=1e-12)
    np.testing.assert_allclose(p.uv[:, 1], p.rest[:, 1] / 2.5, atol=1e-12)
    # the vertex at pixel (nx0, ny1), the notch's lower-left corner
    i, d = p.nearest_vertex([NOTCH[0] * 2.5 / W, (H - NOTCH[3]) * 2.5 / H])
    assert d < 1e-12
    np.testing.assert_allclose(p.uv[i], [NOTCH[0] / W, 1 - NOTCH[3] / H])


def test_background_colour_instead_of_alpha(tmp_path):
    png = _draw(_square_mask(), tmp_path / "white.png", alpha=False)
    r = mesh_from_image(png, _corner_points())
    assert "background colour (255, 255, 255)" in r.notes[0]
    assert r.pattern.area() == pytest.approx(SQUARE_AREA * r.scale ** 2, rel=1e-9)


def test_automatic_points_round_hole_area_within_2_percent(tmp_path):
    png = _draw(_disc_mask(), tmp_path / "disc.png")
    r = mesh_from_image(png, spacing=12)
    exact = DISC_AREA * r.scale ** 2
    assert abs(r.pattern.area() - exact) / exact < 0.02
    c = _centroids_px(r)
    cx, cy, rad = DISC
    assert not _in_box(c, NOTCH).any()
    assert not ((c[:, 0] - cx) ** 2 + (c[:, 1] - cy) ** 2 < (rad - 1) ** 2).any()
    assert (r.pattern.uv >= 0).all() and (r.pattern.uv <= 1).all()
    sheet = SheetModel(r.pattern)
    assert sheet.n_pieces == 1 and len(sheet.boundary_loops) == 2
    # the notch's corners are kept sharp by the outline simplification
    for corner in [(NOTCH[0], NOTCH[3]), (NOTCH[1], NOTCH[3])]:
        _, d = r.pattern.nearest_vertex([corner[0] * r.scale, (H - corner[1]) * r.scale])
        assert d < 1e-9


def test_delete_list_removes_those_triangles(square_png):
    full = mesh_from_image(square_png, _corner_points())
    kept = np.flatnonzero(full.kept)
    drop = [int(kept[0]), int(kept[5])]
    r = mesh_from_image(square_png, _corner_points(), delete=drop)
    assert r.pattern.n_triangles == full.pattern.n_triangles - 2
    def px_area(t):
        (ux, uy), (vx, vy) = full.points[full.delaunay[t][1:]] - full.points[full.delaunay[t][0]]
        return abs(ux * vy - uy * vx) / 2

    lost = sum(px_area(t) for t in drop)
    assert r.pattern.area() == pytest.approx(full.pattern.area() - lost * r.scale ** 2, rel=1e-9)
    with pytest.raises(PatternError, match="--delete 9999"):
        mesh_from_image(square_png, _corner_points(), delete=[9999])


def test_keep_outside_keeps_the_convex_hull(square_png):
    r = mesh_from_image(square_png, _corner_points(), auto_remove=False)
    assert r.pattern.area() == pytest.approx(320 * 320 * r.scale ** 2, rel=1e-9)


def test_obj_round_trip_loads_with_the_image_as_texture(square_png, tmp_path):
    r = mesh_from_image(square_png, _corner_points())
    out = tmp_path / "sub" / "pattern.obj"
    write_textured_obj(out, r.pattern)
    p = pp.load_pattern(out)
    assert p.texture.resolve() == square_png.resolve()
    assert p.n_vertices == r.pattern.n_vertices and p.n_triangles == r.pattern.n_triangles
    np.testing.assert_allclose(p.rest, r.pattern.rest, atol=1e-8)
    np.testing.assert_allclose(p.uv, r.pattern.uv, atol=1e-8)
    assert p.area() == pytest.approx(r.pattern.area(), rel=1e-8)


def test_split_bowties_duplicates_the_shared_vertex():
    # two triangles that touch only at vertex 0
    tri = np.array([[0, 1, 2], [0, 3, 4]])
    new, origin = split_bowties(tri, 5)
    assert len(origin) == 6 and (origin == 0).sum() == 2
    assert new[0, 0] != new[1, 0]
    np.testing.assert_array_equal(origin[new], tri)
    # a proper fan is left alone
    fan = np.array([[0, 1, 2], [0, 2, 3]])
    new, origin = split_bowties(fan, 4)
    assert len(origin) == 4


def test_inside_fraction_counts_samples():
    mask = np.zeros((10, 10), bool)
    mask[:, :5] = True
    pts = np.array([[0, 0], [4, 0], [0, 4], [6, 0], [9, 0], [6, 4]], float)
    frac = inside_fraction(mask, pts, np.array([[0, 1, 2], [3, 4, 5]]))
    np.testing.assert_allclose(frac, [1.0, 0.0])


def test_points_csv_header_comments_and_errors(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("x,y\n# clicks\n1,2\n3.5, 4\n\n5;6\n")
    np.testing.assert_allclose(read_points_csv(f), [[1, 2], [3.5, 4], [5, 6]])
    f.write_text("1,2\n3,4\n5,oops\n")
    with pytest.raises(PatternError, match=r"p.csv:3: bad point"):
        read_points_csv(f)
    f.write_text("1,2\n3,4\n")
    with pytest.raises(PatternError, match="at least 3 points"):
        read_points_csv(f)
    f.write_text("1,2\n3,4\n5,6\n3.0, 4\n")
    with pytest.raises(PatternError, match=r"p.csv:4: point '3.0, 4' repeats line 2"):
        read_points_csv(f)
    f.write_text("x,y\nleft,top\n")
    with pytest.raises(PatternError, match=r"p.csv: no line is a point x,y \(line 1: 'x,y'\)"):
        read_points_csv(f)


def test_automatic_points_of_a_noise_image_lie_inside_it(tmp_path):
    """Random pixels against a border colour: the outline runs along the image's border,
    and its resampled points must not round outside it (they were at -3.6e-15)."""
    for seed in (6, 12):  # 7 of seeds 0-29 rounded outside
        rgb = np.random.default_rng(seed).integers(0, 256, (64, 64, 3)).astype(np.uint8)
        Image.fromarray(rgb).save(tmp_path / "noise.png")
        r = mesh_from_image(tmp_path / "noise.png")
        assert r.pattern.n_triangles > 0 and r.points.min() >= 0 and r.points.max() <= 64


def test_bad_points_are_named(square_png):
    pts = _corner_points()
    pts[4] = (W + 5, 10)
    with pytest.raises(PatternError, match=r"point 4 .* outside the 400 x 400 image"):
        mesh_from_image(square_png, pts)
    pts = _corner_points()
    pts[7] = pts[2]
    with pytest.raises(PatternError, match="point 7 .* repeats"):
        mesh_from_image(square_png, pts)
    with pytest.raises(PatternError, match="one line"):
        mesh_from_image(square_png, np.array([[1, 1], [2, 2], [3, 3.0]]))


def test_mesh_command_with_points_preview_and_delete(square_png, tmp_path, capsys):
    csv = tmp_path / "points.csv"
    csv.write_text("x,y\n" + "\n".join(f"{x},{y}" for x, y in _corner_points()))
    out, prev = tmp_path / "o" / "pat.obj", tmp_path / "preview.png"
    assert main(["mesh", str(square_png), "--points", str(csv), "-o", str(out),
                 "--preview", str(prev)]) == 0
    text = capsys.readouterr().out
    assert "alpha channel" in text and "wrote" in text
    p = pp.load_pattern(out)
    assert p.area() == pytest.approx(SQUARE_AREA / W ** 2, rel=1e-8)
    im = np.asarray(Image.open(prev).convert("RGB"))
    assert im.shape[0] > 100 and im.std() > 10  # a real picture, not a blank page
    # --delete, twice, as the preview numbers them
    n0 = p.n_triangles
    r = mesh_from_image(square_png, _corner_points())
    kept = np.flatnonzero(r.kept)
    assert main(["mesh", str(square_png), "--points", str(csv), "-o", str(out), "-q",
                 "--delete", f"{kept[0]},{kept[1]}", "--delete", str(kept[2])]) == 0
    assert pp.load_pattern(out).n_triangles == n0 - 3


def test_mesh_command_automatic_and_errors(square_png, tmp_path, capsys):
    out = tmp_path / "auto.obj"
    assert main(["mesh", str(square_png), "-o", str(out), "--spacing", "20", "--width", "0.4"]) == 0
    p = pp.load_pattern(out)
    assert p.area() == pytest.approx(SQUARE_AREA * (0.4 / W) ** 2, rel=0.02)
    assert "placed" in capsys.readouterr().out
    assert main(["mesh", str(square_png), "-o", str(tmp_path / "x.ply")]) == 2
    assert "use a .obj name" in capsys.readouterr().err
    assert main(["mesh", str(tmp_path / "missing.png"), "-o", str(out)]) == 2
    assert "no such image" in capsys.readouterr().err
    blank = tmp_path / "blank.png"
    Image.fromarray(np.zeros((50, 50, 4), np.uint8)).save(blank)
    assert main(["mesh", str(blank), "-o", str(out)]) == 2
    assert "no shape found" in capsys.readouterr().err


def test_warns_about_triangles_that_straddle_the_outline(square_png):
    good = mesh_from_image(square_png, _corner_points())
    assert not any(n.startswith("warning") for n in good.notes)
    # without the notch's corners, Delaunay triangles cross the notch's outline
    pts = np.delete(_corner_points(), [1, 2, 3, 4], axis=0)
    r = mesh_from_image(square_png, pts)
    assert any("lie partly outside the shape" in n for n in r.notes)


# ---------------------------------------------------------------------------- line art

LINE_ART_POLY = [(60, 80), (420, 60), (460, 300), (300, 440), (120, 380)]


def _polygon_area(p):
    p = np.array(p, float)
    return 0.5 * abs(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))


def _line_art(path, ink=3, dashed=False):
    """A printed net as a scanner sees it: black outline, a grey fold line from corner 0 to
    corner 3 (solid, or dashed 12 px on / 8 px off), white paper."""
    from PIL import ImageDraw

    im = Image.new("RGB", (500, 500), "white")
    d = ImageDraw.Draw(im)
    d.line(LINE_ART_POLY + [LINE_ART_POLY[0]], fill="black", width=ink, joint="curve")
    a, b = np.array(LINE_ART_POLY[0], float), np.array(LINE_ART_POLY[3], float)
    n = np.linalg.norm(b - a)
    steps = [(0.0, 1.0)] if not dashed else [(t / n, min(t + 12, n) / n)
                                               for t in np.arange(0, n, 20.0)]
    for t0, t1 in steps:
        d.line([tuple(a + t0 * (b - a)), tuple(a + t1 * (b - a))], fill=(40, 40, 40), width=ink)
    im.save(path)
    return path


@pytest.mark.parametrize("ink", [2, 3, 5])
def test_line_art_meshes_the_paper_not_the_ink(tmp_path, ink):
    r = mesh_from_image(_line_art(tmp_path / "net.png", ink), width=500, spacing=15)
    assert any(n.startswith("line art") for n in r.notes)
    assert SheetModel(r.pattern).n_pieces == 1
    assert r.pattern.area() == pytest.approx(_polygon_area(LINE_ART_POLY), rel=0.01)
    # forced off, the ink itself is meshed: a thin band of a few percent of the area
    ink_only = mesh_from_image(tmp_path / "net.png", width=500, spacing=4, line_art=False)
    assert ink_only.pattern.area() < 0.2 * _polygon_area(LINE_ART_POLY)


def test_mesh_cli_line_art_with_real_width(tmp_path, capsys):
    img = _line_art(tmp_path / "net.png")
    out = tmp_path / "net.obj"
    assert main(["mesh", str(img), "-o", str(out), "--width", "210mm", "--spacing", "15"]) == 0
    assert "mm^2" in capsys.readouterr().out
    p = pp.load_pattern(out)
    assert p.units == "mm"
    k = 210 / 500  # mm per pixel
    assert p.area() == pytest.approx(_polygon_area(LINE_ART_POLY) * k * k, rel=0.01)
    lo, hi = p.rest.min(0), p.rest.max(0)
    # the outline spans x = 60..460 px: the middle of its ink, in mm
    assert lo[0] == pytest.approx(60 * k, abs=2 * k) and hi[0] == pytest.approx(460 * k, abs=2 * k)


@pytest.mark.parametrize("dashed", [False, True])
def test_line_art_fold_line_becomes_an_unassigned_crease(tmp_path, dashed):
    r = mesh_from_image(_line_art(tmp_path / "net.png", 3, dashed), width=500, spacing=15)
    p = r.pattern
    cr = p.creases
    assert cr.line_names == ("ink line 0",) and set(cr.assignment) == {"U"}
    # the crease edges lie on the drawn fold (y flipped: rest y = 500 - pixel y), and run
    # from outline to outline: the drawn length within the outline's half ink width
    a, b = (np.array([x, 500.0 - y]) for x, y in (LINE_ART_POLY[0], LINE_ART_POLY[3]))
    d = (b - a) / np.linalg.norm(b - a)
    ends = p.rest[cr.edges].reshape(-1, 2) - a
    assert np.abs(ends @ np.array([-d[1], d[0]])).max() <= 1.5
    total = np.linalg.norm(p.rest[cr.edges[:, 0]] - p.rest[cr.edges[:, 1]], axis=1).sum()
    assert total == pytest.approx(np.linalg.norm(b - a), abs=4.0)
    edges = {tuple(sorted(e)) for t in p.triangles.tolist()
             for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    assert all(tuple(e) in edges for e in cr.edges.tolist())


def test_line_art_of_a_printed_net_finds_its_folds():
    """The gallery's cube net as printed (rendered from its SVG: outline, dash-dot folds,
    glue numbers): the paper is the net's area, the five folds (and not the numbers) are
    candidate creases, each on its drawn line."""
    from pathlib import Path

    png = Path(__file__).resolve().parents[1] / "assets" / "gallery" / "cube_net.png"
    r = mesh_from_image(png, width=180.0, spacing=20, units="mm")
    p = r.pattern
    assert p.units == "mm" and p.area() == pytest.approx(6 * 40.0 ** 2, rel=0.01)
    cr = p.creases
    assert len(cr.line_names) == 5
    # the drawn folds, in mm with y up from the page's bottom (page 180 x 140 mm)
    folds = [((50, 50), (50, 90)), ((90, 50), (90, 90)), ((130, 50), (130, 90)),
             ((50, 50), (90, 50)), ((50, 90), (90, 90))]
    found = []
    for k in range(5):
        pts = p.rest[cr.edges[cr.line == k]].reshape(-1, 2)
        found.append(min(range(5), key=lambda f: np.abs(pts - np.mean(folds[f], axis=0)).sum()))
        a, b = (np.array(q, float) for q in folds[found[-1]])
        d = (b - a) / np.linalg.norm(b - a)
        assert np.abs((pts - a) @ np.array([-d[1], d[0]])).max() <= 0.5
        t = (pts - a) @ d
        assert t.min() == pytest.approx(0.0, abs=0.5) and t.max() == pytest.approx(40.0, abs=0.5)
    assert sorted(found) == [0, 1, 2, 3, 4]

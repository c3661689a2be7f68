"""FOLD files: the shared examples (counts from the JSON, read here on its own), cuts,
re-meshing with a spacing, writing (with a folded frame), and bad input one line each."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from paperpbd.errors import PatternError
from paperpbd.pattern import load_pattern
from paperpbd.pattern.fold import layout_fold, write_fold

DATA = Path(os.environ.get("PAPERPBD_SHARED_DATA",
                           Path(__file__).resolve().parents[1].parent / "shared" / "data"))
FOLD_DIR = DATA / "fold"
needs_data = pytest.mark.skipif(not FOLD_DIR.is_dir(), reason=f"{FOLD_DIR} is absent")


def _is_flat_cp(data) -> bool:
    xyz = np.array(data["vertices_coords"], float)
    return xyz.shape[1] == 2 or np.ptp(xyz[:, 2]) == 0 or "vertices_flatUnfoldCoords" in data


@needs_data
@pytest.mark.parametrize("path", sorted(FOLD_DIR.glob("*.fold")) if FOLD_DIR.is_dir() else [],
                         ids=lambda p: p.name)
def test_shared_fold_files(path):
    data = json.loads(path.read_text())
    if not _is_flat_cp(data):  # a 3D folded form without its crease pattern
        with pytest.raises(PatternError, match=rf"{path.name}: the FOLD faces are not planar"):
            load_pattern(path)
        return
    asg = data["edges_assignment"]
    p, summary = layout_fold(path)
    for kind in "MVU":
        assert int(np.sum(p.creases.assignment == kind)) == asg.count(kind)
    assert summary["pieces"] == 1
    assert p.n_triangles == sum(len(f) - 2 for f in data["faces_vertices"])
    coords = np.array(data.get("vertices_flatUnfoldCoords", data["vertices_coords"]), float)
    assert np.array_equal(p.rest, coords[:, :2])  # FOLD vertex ids and coordinates kept
    rows = [i for i, a in enumerate(asg) if a in "MVU"]
    want = {tuple(sorted(data["edges_vertices"][i])): data["edges_foldAngle"][i] for i in rows}
    got = {tuple(e): a for e, a in zip(p.creases.edges.tolist(), p.creases.angle.tolist(),
                                       strict=True)}
    assert got == want


@needs_data
def test_shared_fold_remeshed_with_spacing():
    p = load_pattern(FOLD_DIR / "diagonal-cp.fold", spacing=0.1)
    assert p.n_vertices > 50
    e = p.creases.edges
    # the valley diagonal from (1, 0) to (0, 1) is a chain of mesh edges summing to sqrt(2)
    a, b = p.rest[e[:, 0]], p.rest[e[:, 1]]
    assert np.abs(a.sum(1) - 1).max() <= 1e-12 and np.abs(b.sum(1) - 1).max() <= 1e-12
    assert abs(np.linalg.norm(a - b, axis=1).sum() - np.sqrt(2)) <= 1e-12
    assert np.all(p.creases.assignment == "V") and np.all(p.creases.angle == 180)


def _square_fold(tmp_path, assignment, extra=None, name="sq.fold"):
    data = {"file_spec": 1.1, "frame_unit": "mm",
            "vertices_coords": [[0, 0], [2, 0], [2, 2], [0, 2], [1, 0], [1, 1]],
            "faces_vertices": [[0, 4, 5, 3], [4, 1, 2, 5], [3, 5, 2]],
            "edges_vertices": [[0, 4], [4, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 3],
                               [5, 2]],
            "edges_assignment": ["B", "B", "B", "B", "B", assignment, "M", "F"],
            "edges_foldAngle": [0, 0, 0, 0, 0, 90, -45, 0]}
    data.update(extra or {})
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def test_fold_polygons_cuts_units_and_round_trip(tmp_path):
    p, _ = layout_fold(_square_fold(tmp_path, "V"))
    assert p.units == "mm" and p.n_triangles == 5
    assert sorted(p.creases.assignment.tolist()) == ["M", "V"]
    assert sorted(p.creases.angle.tolist()) == [-45.0, 90.0]
    # a cut from the boundary (4) to the middle (5): vertex 4 splits in two, 5 stays shared
    c, _ = layout_fold(_square_fold(tmp_path, "C", name="cut.fold"))
    assert c.n_vertices == 7 and list(c.creases.assignment) == ["M"]
    assert np.sum(np.all(c.rest == [1, 0], axis=1)) == 2
    assert np.sum(np.all(c.rest == [1, 1], axis=1)) == 1
    # written back and read again: same vertices, faces and creases; a folded frame
    out = write_fold(tmp_path / "out.fold", p, positions=np.c_[p.rest, np.zeros(6)])
    q = load_pattern(out)
    assert np.array_equal(q.rest, p.rest) and np.array_equal(q.triangles, p.triangles)
    assert {tuple(e): a for e, a in zip(q.creases.edges.tolist(), q.creases.angle.tolist(),
                                        strict=True)} == \
        {tuple(e): a for e, a in zip(p.creases.edges.tolist(), p.creases.angle.tolist(),
                                     strict=True)}
    frame = json.loads(out.read_text())["file_frames"][0]
    assert frame["frame_classes"] == ["foldedForm"] and len(frame["vertices_coords"][0]) == 3


@pytest.mark.parametrize("extra, match", [
    ({"vertices_coords": [[0, 0, 0], [2, 0, 0], [2, 2, 1], [0, 2, 0], [1, 0, 0], [1, 1, 0]]},
     r"sq.fold: the FOLD faces are not planar in 2D: vertex 2 has z = 1"),
    ({"faces_vertices": []}, r"sq.fold: the FOLD file has no faces_vertices"),
    ({"edges_assignment": ["B", "B", "B", "B", "B", "X", "M", "F"]},
     r"FOLD edge 5 has unknown assignment 'X'"),
    ({"edges_vertices": [[0, 4], [4, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 3], [0, 2]]},
     r"FOLD edge 7 \(0, 2\) is not an edge of any face"),
])
def test_bad_fold_one_line(tmp_path, extra, match):
    with pytest.raises(PatternError, match=match) as err:
        load_pattern(_square_fold(tmp_path, "V", extra))
    assert "\n" not in str(err.value)


def test_unreadable_fold(tmp_path):
    bad = tmp_path / "bad.fold"
    bad.write_text("{not json")
    with pytest.raises(PatternError, match=r"bad.fold: unreadable FOLD file"):
        load_pattern(bad)


def test_fold_faces_from_edges(tmp_path):
    # the square of _square_fold without faces: meshed from its edges on request
    path = _square_fold(tmp_path, "V", {"faces_vertices": []}, name="edges.fold")
    p = load_pattern(path, faces_from_edges=True)
    assert abs(p.area() - 4.0) <= 1e-12 and p.units == "mm"
    assert sorted(set(p.creases.line_names)) == ["FOLD edge 5", "FOLD edge 6"]
    # the V from (1, 0) to (1, 1) at 90 degrees, as mesh edges along x = 1
    v = p.creases.assignment == "V"
    assert np.all(p.creases.angle[v] == 90.0)
    assert np.abs(p.rest[p.creases.edges[v]][..., 0] - 1.0).max() <= 1e-12


def test_svg_pattern_written_as_fold_reads_back_the_same(tmp_path):
    svg = tmp_path / "cp.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10">'
                   '<rect x="0" y="0" width="10" height="10" stroke="#000" fill="none"/>'
                   '<path d="M0,0 L10,10" stroke="#f00" opacity="0.5"/>'
                   '<path d="M0,10 L10,0" stroke="#f0f"/></svg>')
    p = load_pattern(svg, spacing=1.0)
    q = load_pattern(write_fold(tmp_path / "cp.fold", p))
    assert np.array_equal(q.rest, p.rest) and np.array_equal(q.triangles, p.triangles)
    assert q.units == p.units == "px"

    def rows(pat):
        c = pat.creases
        return {tuple(e): (a, "nan" if np.isnan(x) else x)
                for e, a, x in zip(c.edges.tolist(), c.assignment, c.angle, strict=True)}

    assert rows(q) == rows(p)
    assert {a for a, _ in rows(p).values()} == {"M", "F"}  # -90 degree mountain, free crease
    assert {x for a, x in rows(p).values() if a == "M"} == {-90.0}


def test_fold_flat_faces_hold_every_other_interior_edge_at_zero(tmp_path):
    """``flat_faces``: the two quadrilateral faces' ear-clip diagonals and the flat 'F'
    edge become creases held at 0 degrees (hard rows); the V and M creases keep their
    angles.  Meshed with a spacing, every interior mesh edge off the drawn lines."""
    from paperpbd.constraints.crease import crease_constraints

    path = _square_fold(tmp_path, "V")
    plain, held = load_pattern(path), load_pattern(path, flat_faces=True)
    assert len(plain.creases) == 2 and len(held.creases) == 5  # + 2 diagonals, + the F edge
    zero = held.creases.angle == 0
    assert zero.sum() == 3 and sorted(held.creases.angle[~zero].tolist()) == [-45.0, 90.0]
    assert np.isinf(crease_constraints(held).weight[zero]).all()
    tri = held.triangles
    sides = np.unique(np.sort(np.stack([tri.ravel(), tri[:, [1, 2, 0]].ravel()], 1), 1),
                      axis=0, return_counts=True)
    assert len(held.creases) == int((sides[1] == 2).sum())  # every interior edge
    meshed = load_pattern(path, spacing=0.2, flat_faces=True)
    tri = meshed.triangles
    _, count = np.unique(np.sort(np.stack([tri.ravel(), tri[:, [1, 2, 0]].ravel()], 1), 1),
                         axis=0, return_counts=True)
    assert len(meshed.creases) == int((count == 2).sum())
    assert (meshed.creases.angle != 0).sum() == len(load_pattern(path, spacing=0.2).creases) - \
        (load_pattern(path, spacing=0.2).creases.assignment == "F").sum()


import meshio
import numpy as np
import pytest

import paperpbd as pp
from paperpbd.errors import PatternError


def _write(path, text):
    path.write_text(text)
    return path


def test_obj_with_separate_uv_indices(tmp_path):
    obj = _write(tmp_path / "p.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                 "vt 0 0\nvt 0.5 0\nvt 0.5 0.5\nvt 0 0.5\nvt 0.9 0.9\n"
                 "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
    p = pp.load_pattern(obj)
    assert p.n_vertices == 4 and p.n_triangles == 2
    assert np.allclose(p.uv[[0, 1, 2, 3]], [[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]])


@pytest.mark.parametrize("ext", [".ply", ".vtu", ".vtk", ".obj"])
def test_meshio_formats_load(tmp_path, ext):
    src = pp.patterns.rectangle(1, 0.5, 4, 2)
    path = tmp_path / f"p{ext}"
    pp.write_mesh(path, src, pp.SheetModel(src).flat_positions())
    p = pp.load_pattern(path)
    assert np.allclose(p.rest, src.rest) and np.array_equal(p.triangles, src.triangles)


def test_tilted_planar_input_is_rotated_flat(tmp_path):
    src = pp.patterns.rectangle(1, 0.5, 4, 2)
    x = pp.SheetModel(src).flat_positions()
    c, s = np.cos(0.7), np.sin(0.7)
    tilted = x @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]]).T + [3, 2, 1]
    meshio.write(tmp_path / "t.vtu", meshio.Mesh(tilted, [("triangle", src.triangles)]))
    p = pp.load_pattern(tmp_path / "t.vtu")
    sheet, ref = pp.SheetModel(p), pp.SheetModel(src)
    assert np.allclose(sheet.edge_rest_length, ref.edge_rest_length, atol=1e-12)


def test_non_planar_input_is_an_error(tmp_path):
    src = pp.patterns.rectangle(1, 0.5, 4, 2)
    x = pp.SheetModel(src).flat_positions()
    x[7, 2] = 0.2
    meshio.write(tmp_path / "bent.ply", meshio.Mesh(x, [("triangle", src.triangles)]))
    with pytest.raises(PatternError, match=r"bent.ply: the mesh is not planar \(vertex 7"):
        pp.load_pattern(tmp_path / "bent.ply")


@pytest.mark.parametrize("name, text, message", [
    ("missing.obj", None, "no such file"),
    ("p.xyz", "hello", "cannot read pattern format '.xyz'"),
    ("p.obj", "v 0 0 0\nv 1 0 0\n", "the mesh has no triangles"),
    ("p.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "face refers to vertex 9"),
    ("p.obj", "v 0 0 zero\n", r"p.obj:1: malformed OBJ line"),
    ("p.ply", "this is not a ply file", "cannot read mesh"),
])
def test_unreadable_files_are_named(tmp_path, name, text, message):
    path = tmp_path / name
    if text is not None:
        path.write_text(text)
    with pytest.raises(PatternError, match=message):
        pp.load_pattern(path)


def test_texture_that_is_not_an_image(tmp_path):
    src = pp.patterns.rectangle(1, 0.5, 4, 2)
    path = tmp_path / "p.obj"
    pp.write_mesh(path, src, pp.SheetModel(src).flat_positions())
    (tmp_path / "fake.png").write_text("not a png")
    with pytest.raises(PatternError, match="fake.png is not a readable image"):
        pp.load_pattern(path, texture=tmp_path / "fake.png")
    with pytest.raises(PatternError, match="texture image .*nope.png not found"):
        pp.load_pattern(path, texture=tmp_path / "nope.png")


def test_write_is_atomic_and_leaves_no_partial_file(tmp_path, monkeypatch):
    src = pp.patterns.rectangle(1, 0.5, 4, 2)
    out = tmp_path / "out.vtu"
    out.write_text("old")

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(meshio, "write", boom)
    with pytest.raises(KeyboardInterrupt):
        pp.write_mesh(out, src, pp.SheetModel(src).flat_positions())
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.vtu"]


def test_outputs_get_ordinary_file_permissions(tmp_path):
    import os

    src = pp.patterns.rectangle(1, 0.5, 4, 2)
    out = pp.write_mesh(tmp_path / "out.vtu", src, pp.SheetModel(src).flat_positions())
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask

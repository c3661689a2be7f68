"""unfold: closed models cut into nets with exact edge lengths, creases, seams, no overlap."""

import itertools
import json
import math

import meshio
import numpy as np
import pytest

from paperpbd.cli.main import main
from paperpbd.constraints.crease import crease_constraints, fold_angle
from paperpbd.constraints.glue import glue_gaps, seam_constraints
from paperpbd.errors import PatternError
from paperpbd.pattern.io import load_pattern
from paperpbd.pattern.unfold import read_model, triangles_overlap, unfold_mesh
from paperpbd.sheet import SheetModel
from tests.reference import triangle_intersection_area


def outward(points, faces):
    """Wind each face of a convex solid centred at the origin counter-clockwise from outside."""
    out = []
    for f in faces:
        p = points[list(f)]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        out.append(list(f) if n @ p.mean(0) > 0 else list(f)[::-1])
    return out


def triangles_by_edge_length(points, edge):
    """Every triple of vertices pairwise ``edge`` apart (the faces of a deltahedron)."""
    n = len(points)
    d = np.linalg.norm(points[:, None] - points[None], axis=2)
    adj = np.isclose(d, edge)
    return [t for t in itertools.combinations(range(n), 3)
            if adj[t[0], t[1]] and adj[t[1], t[2]] and adj[t[0], t[2]]]


def cube():
    p = np.array(list(itertools.product([0.0, 1.0], repeat=3))) - 0.5
    quads = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    # a quad's vertices in cyclic order: those above are, after outward() reverses some
    return p, outward(p, quads), 1.0, -90.0


def octahedron():
    p = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    faces = triangles_by_edge_length(p, math.sqrt(2))
    return p, outward(p, faces), math.sqrt(2), -(180 - math.degrees(math.acos(-1 / 3)))


def icosahedron():
    g = (1 + math.sqrt(5)) / 2
    p = np.array([[0, a, b * g] for a in (-1, 1) for b in (-1, 1)]
                 + [[a, b * g, 0] for a in (-1, 1) for b in (-1, 1)]
                 + [[b * g, 0, a] for a in (-1, 1) for b in (-1, 1)], float)
    faces = triangles_by_edge_length(p, 2.0)
    return p, outward(p, faces), 2.0, -(180 - math.degrees(math.acos(-math.sqrt(5) / 3)))


def bumpy_sphere(nu=16, nv=8, amp=0.5, seed=1):
    """A UV sphere with random radii: star-shaped, so its ring triangulation stays a closed
    surface, and far from convex, so a single-piece net would overlap."""
    pts = [[0, 0, 1]]
    for i in range(1, nv):
        th = math.pi * i / nv
        pts += [[math.sin(th) * math.cos(2 * math.pi * j / nu),
                 math.sin(th) * math.sin(2 * math.pi * j / nu), math.cos(th)] for j in range(nu)]
    pts.append([0, 0, -1])
    p = np.array(pts) * (1 + amp * np.random.default_rng(seed).uniform(-1, 1, len(pts)))[:, None]

    def ring(i, j):
        return 1 + (i - 1) * nu + j % nu

    faces = [[0, ring(1, j), ring(1, j + 1)] for j in range(nu)]
    for i in range(1, nv - 1):
        for j in range(nu):
            faces += [[ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)],
                      [ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]]
    faces += [[len(p) - 1, ring(nv - 1, j + 1), ring(nv - 1, j)] for j in range(nu)]
    return p, faces


def model_edges(faces):
    """Polygon boundary edges (sorted vertex pairs) of a model."""
    return {tuple(sorted((f[k], f[(k + 1) % len(f)]))) for f in faces for k in range(len(f))}


def check_net(net, points, faces, folded_faces=None):
    """Everything a net must satisfy, against the model; returns the crease angles.
    ``folded_faces``: the faces whose edges are folds or cuts (default ``faces``; a
    non-planar polygon's triangles fold apart)."""
    edges_of_model = model_edges(faces if folded_faces is None else folded_faces)
    pat = net.pattern
    mv = net.model_vertex
    # net triangle corners are copies of the model triangle's corners, of its own face
    np.testing.assert_array_equal(mv[pat.triangles], net.model_triangles)
    for t, f in zip(net.model_triangles, net.triangle_face, strict=True):
        assert set(t) <= set(faces[f])
    # edge lengths equal the model's
    for a, b in ((0, 1), (1, 2), (2, 0)):
        ln = np.linalg.norm(pat.rest[pat.triangles[:, a]] - pat.rest[pat.triangles[:, b]], axis=1)
        lm = np.linalg.norm(points[net.model_triangles[:, a]] - points[net.model_triangles[:, b]],
                            axis=1)
        np.testing.assert_allclose(ln, lm, rtol=0, atol=1e-12)
    # no two net triangles overlap (exact clipping on the pairs whose boxes meet)
    xy = pat.rest[pat.triangles]
    lo, hi = xy.min(1), xy.max(1)
    scale = np.linalg.norm(lo.min(0) - hi.max(0))
    for i, j in itertools.combinations(range(len(xy)), 2):
        if (lo[i] < hi[j]).all() and (lo[j] < hi[i]).all():
            assert triangle_intersection_area(xy[i], xy[j]) < 1e-12 * scale ** 2, (i, j)
    # the spanning forest: F - 1 creases in a piece of F faces (besides the polygon
    # diagonals, which are creases held at 0 degrees)
    diagonal = {tuple(e) for e in net.flat_edges.tolist()}
    is_diagonal = np.array([tuple(e) in diagonal for e in pat.creases.edges.tolist()], bool)
    np.testing.assert_array_equal(pat.creases.angle[is_diagonal], 0.0)
    assert is_diagonal.sum() == len(net.flat_edges)
    tree = pat.creases.edges[~is_diagonal]
    crease_piece = net.piece[[np.flatnonzero((pat.triangles == e[0]).any(1))[0]
                              for e in tree]]
    for p in range(net.n_pieces):
        n_faces = len(np.unique(net.triangle_unit[net.piece == p]))
        assert (crease_piece == p).sum() == n_faces - 1
    # each model edge is folded (a crease) or cut (exactly one seam); diagonals are flat
    creased = [tuple(sorted(mv[e])) for e in tree]
    cut = [tuple(sorted(mv[s.a])) for s in pat.seams]
    assert len(set(creased)) == len(creased) and len(set(cut)) == len(cut)
    assert not set(creased) & set(cut)
    assert set(creased) | set(cut) == edges_of_model
    assert {tuple(sorted(mv[e])) for e in net.flat_edges}.isdisjoint(edges_of_model)
    boundary = {tuple(sorted(e)) for e in SheetModel(pat).boundary_edges.tolist()}
    for s in pat.seams:
        np.testing.assert_array_equal(mv[s.a], mv[s.b])  # a[0] meets b[0], a[1] meets b[1]
        assert tuple(sorted(s.a)) in boundary and tuple(sorted(s.b)) in boundary
    # at the model's own positions every crease is at its target and every seam closed
    x = points[mv]
    creases = crease_constraints(pat)
    np.testing.assert_allclose(fold_angle(x, creases.verts), creases.target, atol=1e-12)
    glue = seam_constraints(pat)
    assert glue_gaps(x, glue).max() < 1e-12
    assert glue_gaps(np.column_stack([pat.rest, np.zeros(pat.n_vertices)]), glue).min() > 0
    return pat.creases.angle[~is_diagonal]


@pytest.mark.parametrize("solid", [cube, octahedron, icosahedron])
def test_platonic_nets_are_exact(solid):
    points, faces, edge, dihedral = solid()
    net = unfold_mesh(points, faces)
    angles = check_net(net, points, faces)
    assert net.n_pieces == 1
    assert len(net.pattern.creases) == len(faces) - 1 + len(net.flat_edges)
    np.testing.assert_allclose(angles, dihedral, atol=1e-12)
    folded = net.pattern.creases.angle != 0  # polygon diagonals are held at 0
    assert (net.pattern.creases.assignment[folded] == "M").all()  # convex: printed side out
    # cube: quads are fanned into 2 triangles whose diagonal is flat, never a crease
    assert len(net.flat_edges) == (6 if solid is cube else 0)


def test_inward_winding_is_turned_outwards():
    points, faces, _, dihedral = cube()
    net = unfold_mesh(points, [f[::-1] for f in faces])
    check_net(net, points, faces)
    np.testing.assert_allclose(check_net(net, points, faces), dihedral, atol=1e-12)


def test_a_nonconvex_model_splits_into_pieces_without_overlap():
    points, faces = bumpy_sphere()
    net = unfold_mesh(points, faces)
    assert net.n_pieces > 1
    angles = check_net(net, points, faces)
    assert (angles > 0).any() and (angles < 0).any()  # valleys and mountains
    xy = net.pattern.rest[net.pattern.triangles]
    ov = triangles_overlap(xy, xy, 1e-9)
    np.fill_diagonal(ov, False)
    assert not ov.any()


def test_bad_models_are_one_line_errors():
    points, faces, _, _ = cube()
    with pytest.raises(PatternError, match="has a face on one side only"):
        unfold_mesh(points, faces[:-1])
    flipped = [faces[0][::-1]] + faces[1:]
    with pytest.raises(PatternError, match="used twice in the same direction"):
        unfold_mesh(points, flipped)
    with pytest.raises(PatternError, match="face 0 has 2 vertices"):
        unfold_mesh(points, [[0, 1]] + faces)


def test_cli_writes_a_net_its_marks_and_the_assembly_scene(tmp_path, capsys):
    points, faces, _, dihedral = icosahedron()
    model = tmp_path / "ico.ply"
    meshio.write(model, meshio.Mesh(points, [("triangle", np.array(faces))]))
    out, scene = tmp_path / "net" / "ico_net.obj", tmp_path / "ico_assemble.json"
    assert main(["unfold", str(model), "-o", str(out), "--scene", str(scene)]) == 0
    assert "19 creases, 11 seams" in capsys.readouterr().out
    pat = load_pattern(out)  # the creases and seams come back from net/ico_net.marks.json
    assert pat.n_vertices == 22 and len(pat.creases) == 19 and len(pat.seams) == 11
    np.testing.assert_allclose(pat.creases.angle, dihedral, atol=1e-12)
    marks = json.loads((tmp_path / "net" / "ico_net.marks.json").read_text())
    mv = np.array(marks["model_vertex"])
    # the reread net is the unfolded one: edge lengths of the model
    e = SheetModel(pat).edges
    np.testing.assert_allclose(np.linalg.norm(pat.rest[e[:, 0]] - pat.rest[e[:, 1]], axis=1),
                               np.linalg.norm(points[mv[e[:, 0]]] - points[mv[e[:, 1]]], axis=1),
                               atol=1e-12)
    glue = seam_constraints(pat)
    assert glue_gaps(points[mv], glue).max() < 1e-12
    s = json.loads(scene.read_text())
    assert s["pattern"] == "net/ico_net.obj"
    kinds = [next(iter(step)) for step in s["steps"]]
    assert kinds == ["grab", "fold", "glue", "solve"]
    assert s["steps"][1]["fold"] == {"creases": "all", "fraction": 1.0, "frames": 60}
    assert s["steps"][2]["glue"] == {"seams": "all", "frames": 40}
    assert main(["unfold", str(tmp_path / "missing.obj"), "-o", str(out)]) == 2


def test_polygons_nonplanar_nonconvex_and_split_vertices(tmp_path):
    # a square pyramid: the base quad is planar (one face, a flat diagonal)
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0.7]], float)
    faces = [[0, 3, 2, 1], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]
    net = unfold_mesh(p, faces)
    check_net(net, p, faces)
    assert len(net.flat_edges) == 1 and len(net.pattern.creases) == 4 + 1
    # lift one base corner: the base quad is no longer planar, its triangles fold apart
    q = p.copy()
    q[2, 2] = -0.2
    net = unfold_mesh(q, faces)
    assert len(net.flat_edges) == 0 and len(net.pattern.creases) == 5
    check_net(net, q, faces, folded_faces=[[0, 3, 2], [0, 2, 1]] + faces[1:])
    # a dart (non-convex quad) cannot be fanned
    dart = np.array([[0, 0, 0], [1, 0.3, 0], [0, 1, 0], [0.4, 0.4, 0], [0.3, 0.3, 1]], float)
    with pytest.raises(PatternError, match="face 0 is not convex"):
        unfold_mesh(dart, [[0, 3, 2, 1]] + [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    # an OBJ whose faces use their own copies of the vertices is merged back into a solid
    points, faces, _, dihedral = octahedron()
    lines = [f"v {' '.join(map(str, points[v]))}" for f in faces for v in f]
    lines += [f"f {3 * k + 1} {3 * k + 2} {3 * k + 3}" for k in range(len(faces))]
    (tmp_path / "soup.obj").write_text("\n".join(lines) + "\n")
    pts, polys = read_model(tmp_path / "soup.obj")
    assert len(pts) == 6
    net = unfold_mesh(pts, polys)
    np.testing.assert_allclose(net.pattern.creases.angle, dihedral, atol=1e-12)


def test_a_bad_marks_file_is_a_one_line_error(tmp_path):
    points, faces, _, _ = octahedron()
    net = unfold_mesh(points, faces)
    from paperpbd.pattern.unfold import write_net

    write_net(net, tmp_path / "net.obj")
    side = tmp_path / "net.marks.json"
    data = json.loads(side.read_text())
    assert load_pattern(tmp_path / "net.obj").seams[0].a.tolist() == data["seams"][0]["a"]
    data["vertices"] = 11
    side.write_text(json.dumps(data))
    with pytest.raises(PatternError, match="net.marks.json: written for a mesh of 11 vertices"):
        load_pattern(tmp_path / "net.obj")
    data["vertices"] = 10
    data["creases"][0]["edge"] = [0, 10]
    side.write_text(json.dumps(data))
    with pytest.raises(PatternError, match=r"creases\[0\]: vertex 10 is not in 0..9"):
        load_pattern(tmp_path / "net.obj")
    side.write_text("{not json")
    with pytest.raises(PatternError, match="cannot read marks file"):
        load_pattern(tmp_path / "net.obj")


def test_a_model_file_with_rounded_coordinates_keeps_its_quads_flat(tmp_path):
    """Model files round their coordinates: a cube 3.7 cm across, turned, written with
    6 decimals (in metres) as an OBJ exporter does, had no planar quad (their diagonals
    folded by up to 0.003 degrees), so each quad's diagonal became a mountain or valley
    crease of the net.  Within FLAT_DEGREES a polygon is planar."""
    from scipy.spatial.transform import Rotation

    points, faces, _, _ = cube()
    turn = Rotation.random(random_state=1).as_matrix()
    moved = (points - points.mean(0)) @ turn.T * (0.037 / np.ptp(points[:, 0])) + 0.1
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in moved]
    lines += ["f " + " ".join(str(v + 1) for v in f) for f in faces]
    (tmp_path / "cube.obj").write_text("\n".join(lines) + "\n")
    pts, polys = read_model(tmp_path / "cube.obj")
    tilt = []
    for f in polys:  # the file's quads are not planar to the last digit
        n = [np.cross(pts[f[k]] - pts[f[0]], pts[f[k + 1]] - pts[f[0]]) for k in (1, 2)]
        tilt.append(math.degrees(math.acos(min(1.0, n[0] @ n[1] / np.linalg.norm(n[0])
                                                / np.linalg.norm(n[1])))))
    assert max(tilt) > 1e-4
    net = unfold_mesh(pts, polys)
    assert len(net.flat_edges) == 6
    folded = net.pattern.creases.angle != 0
    assert folded.sum() == len(faces) - 1
    np.testing.assert_allclose(np.abs(net.pattern.creases.angle[folded]), 90.0, atol=1e-2)

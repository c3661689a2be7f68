"""Cones that papercraft needs: an apex given as a pattern point off the sheet (a
frustum, a lampshade) and a cone limited to a region (a local closure)."""

import numpy as np
import pytest

from paperpbd.core.geometry import rigid_align
from paperpbd.errors import SceneError
from paperpbd.scene import parse_scene, run_scene

FRUSTUM = {"generator": "annulus_sector", "inner_radius": 0.5, "radius": 1.0, "angle": 120,
           "n_radial": 4, "n_angular": 40}
FRUSTUM_CONE = {"a": {"near": [1, 0]}, "b": {"near": [-0.5, 0.866]}, "apex": [0, 0]}


def test_an_annulus_sector_closes_into_the_exact_frustum(tmp_path):
    """Apex at the sector's centre, off the sheet.  Reference from first principles: a
    vertex at slant distance l and pattern angle psi (about the apex, phi = 120 degrees
    the sector's angle) lies on the circle of radius r = (phi / 2 pi) l at height
    -sqrt(l^2 - r^2) below the apex, at azimuth psi 2 pi / phi."""
    scene = parse_scene({"pattern": FRUSTUM,
                         "steps": [{"cone": FRUSTUM_CONE},
                                   {"solve": {"tolerance": 1e-8, "max_iterations": 100}}]},
                        "f.json", tmp_path)
    run = run_scene(scene)
    r, x = scene.pattern.rest, run.sim.positions
    l, psi, phi = np.linalg.norm(r, axis=1), np.arctan2(r[:, 1], r[:, 0]), 2 * np.pi / 3
    rad = phi / (2 * np.pi) * l
    az = psi * 2 * np.pi / phi
    exact = np.column_stack([rad * np.cos(az), rad * np.sin(az), -np.sqrt(l * l - rad * rad)])
    rms = np.sqrt(((rigid_align(x, exact) - exact) ** 2).sum(1).mean())
    assert rms < 1e-3 * scene.pattern.size
    # the two straight edges meet vertex by vertex, and nothing stretched
    a_edge = np.flatnonzero(np.abs(psi) < 1e-9)
    b_edge = np.flatnonzero(np.abs(psi - phi) < 1e-9)
    a_edge, b_edge = a_edge[np.argsort(l[a_edge])], b_edge[np.argsort(l[b_edge])]
    assert len(a_edge) == len(b_edge) == 5
    assert np.linalg.norm(x[a_edge] - x[b_edge], axis=1).max() < 1e-9
    assert run.sim.max_strain() < 1e-9
    assert run.shapings[0]["mode"] == "placed"


def test_the_frustum_also_closes_over_frames_with_the_points_grabbed(tmp_path):
    scene = parse_scene({"pattern": FRUSTUM,
                         "steps": [{"grab": [FRUSTUM_CONE["a"], FRUSTUM_CONE["b"]]},
                                   {"cone": {**FRUSTUM_CONE, "frames": 10}}]},
                        "f.json", tmp_path)
    run = run_scene(scene)
    x = run.sim.positions
    step = scene.steps[1][1]
    assert np.linalg.norm(x[step.a] - x[step.b]) < 1e-9
    assert run.sim.max_strain() < 1e-6


def test_a_cone_limited_to_a_region_leaves_the_rest_where_it_was(tmp_path):
    """A disc with a 60-degree wedge cut out; the wedge closed only within two rings of
    faces around the centre: every vertex outside the region keeps its position bit for
    bit, A and B meet, and the region's own edges keep their lengths (the sector is
    meshed along rays, so the exact map is isometric there)."""
    scene = parse_scene({"pattern": {"generator": "sector", "radius": 1.0, "angle": 300,
                                     "n_radial": 8, "n_angular": 30},
                         "steps": [{"cone": {"a": {"near": [0.25, 0]},
                                             "b": {"near": [0.125, -0.2165]},
                                             "region": {"around": {"near": [0, 0]},
                                                        "rings": 2}}}]}, "r.json", tmp_path)
    step = scene.steps[0][1]
    run = run_scene(scene)
    sheet, x = scene.sheet, run.sim.positions
    inside = np.zeros(sheet.n_vertices, bool)
    inside[step.region] = True
    rest_l = np.linalg.norm(scene.pattern.rest, axis=1)
    assert np.array_equal(inside, rest_l < 0.25 + 1e-9)  # two rings of an 8-ring sector
    assert np.array_equal(x[~inside], sheet.flat_positions()[~inside])
    assert np.linalg.norm(x[step.a] - x[step.b]) < 1e-12
    e = sheet.edges
    both = inside[e[:, 0]] & inside[e[:, 1]]
    length = np.linalg.norm(x[e[both, 0]] - x[e[both, 1]], axis=1)
    np.testing.assert_allclose(length, sheet.edge_rest_length[both], rtol=1e-12)
    assert np.ptp(x[inside, 2]) > 0.1  # it did close: the centre rose out of the plane


@pytest.mark.parametrize("cone, msg", [
    ({**FRUSTUM_CONE, "apex": [0, 0, 0]}, r"steps\[0\].cone.apex: expected a list of 2"),
    ({**FRUSTUM_CONE, "region": {"around": {"near": [0.5, 0]}}},
     r"steps\[0\].cone.region: a \(vertex \d+\) is outside the region"),
    ({**FRUSTUM_CONE, "region": [0, 1, 2], "frames": 5}, "applied at once"),
    ({**FRUSTUM_CONE, "region": [0, 1]}, r"region: expected at least 3"),
    ({**FRUSTUM_CONE, "region": {"around": 0, "rings": 0}}, r"region.rings"),
])
def test_cone_apex_and_region_errors_name_the_key(tmp_path, cone, msg):
    steps = [{"grab": [FRUSTUM_CONE["a"], FRUSTUM_CONE["b"]]}, {"cone": cone}]
    if "frames" not in cone:
        steps = steps[1:]
    with pytest.raises(SceneError, match=msg) as err:
        parse_scene({"pattern": FRUSTUM, "steps": steps}, "e.json", tmp_path)
    assert "\n" not in str(err.value)


def test_an_apex_point_inside_the_sheet_is_refused_in_one_line(tmp_path):
    """Seen from a point inside the sheet the sheet spans the full turn: no cone."""
    scene = parse_scene({"pattern": FRUSTUM, "steps": [{"cone": {**FRUSTUM_CONE,
                                                                 "apex": [0.75, 0.4]}}]},
                        "e.json", tmp_path)
    with pytest.raises(SceneError) as err:
        run_scene(scene)
    assert "\n" not in str(err.value) and "cone" in str(err.value)


def test_a_region_cone_closes_the_five_faces_around_a_net_vertex_into_an_icosahedron_cap(
        tmp_path):
    """Five unit equilateral triangles around a net vertex (the 60-degree gap an
    icosahedron net leaves there), with five more triangles of the net beyond them: a
    cone limited to one ring around the vertex closes the gap and makes the exact cap,
    a regular pentagonal pyramid (rim a regular pentagon of side 1, circumradius
    R = 1 / (2 sin 36 deg), apex height sqrt(1 - R^2)); the triangles beyond keep their
    positions bit for bit."""
    from paperpbd.pattern.io import write_mesh
    from paperpbd.pattern.pattern import Pattern

    ang = np.radians(60.0 * np.arange(6))
    rim = np.column_stack([np.cos(ang), np.sin(ang)])
    outer = [rim[i] + rim[i + 1] for i in range(5)]  # the net's next triangles outwards
    rest = np.vstack([[0.0, 0.0], rim, outer])
    tri = [[0, 1 + i, 2 + i] for i in range(5)] + [[1 + i, 7 + i, 2 + i] for i in range(5)]
    net = Pattern.from_arrays(rest, tri)
    write_mesh(tmp_path / "cap.obj", net, np.column_stack([rest, np.zeros(len(rest))]))
    scene = parse_scene({"pattern": "cap.obj",
                         "steps": [{"cone": {"a": 1, "b": 6,
                                             "region": {"around": 0, "rings": 1}}}]},
                        "cap.json", tmp_path)
    x = run_scene(scene).sim.positions
    assert np.array_equal(x[7:], np.column_stack([rest[7:], np.zeros(5)]))
    r_pent = 1 / (2 * np.sin(np.radians(36)))
    az = np.radians(72.0 * np.arange(6))  # rim 0 and rim 5 meet
    cap = np.vstack([[0, 0, np.sqrt(1 - r_pent ** 2)],
                     np.column_stack([r_pent * np.cos(az), r_pent * np.sin(az), np.zeros(6)])])
    got = x[:7]
    assert np.abs(rigid_align(got, cap) - cap).max() < 1e-9

"""shaping.shape_simulator (a cylinder or cone on a Simulator) and the hard shaping cases
of issue 6."""

import numpy as np
import pytest

import paperpbd as pp
from paperpbd.errors import PaperpbdError
from paperpbd.scene import parse_scene
from paperpbd.shaping import shape_simulator
from tests.conftest import ends


def test_shape_simulator_cylinder_rolls_and_retargets(strip_sheet):
    sim = pp.Simulator(strip_sheet, method="newton")
    a, b = ends(strip_sheet.pattern)
    sim.grab([a, b])
    info = shape_simulator(sim, "cylinder", a, b, distance=0.0)
    assert info["shape"] == "cylinder"
    assert np.linalg.norm(sim.control.target_of(a) - sim.control.target_of(b)) < 1e-12
    sim.solve(1e-6, 50)
    assert sim.max_strain() < 1e-6
    # a closed tube: every vertex at the same distance from the axis (the y direction)
    x = sim.positions
    once = strip_sheet.rest[:, 0] < 1 - 1e-9  # the last column closes onto the first
    centre = x[once][:, [0, 2]].mean(0)
    r = np.linalg.norm(x[:, [0, 2]] - centre, axis=1)
    assert np.ptp(r) / r.mean() < 0.02


def test_shape_simulator_cone_closes_a_sector():
    p = pp.patterns.sector(1.0, 120, 8)
    sheet = pp.SheetModel(p)
    a, _ = p.nearest_vertex([1, 0])
    b, _ = p.nearest_vertex([np.cos(np.radians(120)), np.sin(np.radians(120))])
    sim = pp.Simulator(sheet, method="newton")
    sim.grab([a, b])
    info = shape_simulator(sim, "cone", a, b, distance=0.0)
    assert info["shape"] == "cone"
    sim.solve(1e-6, 50)
    assert sim.max_strain() < 1e-6
    assert np.linalg.norm(sim.positions[a] - sim.positions[b]) < 1e-9


def test_cone_whose_apex_is_a_constraint_point_is_an_error():
    p = pp.patterns.sector(1.0, 120, 8)
    sheet = pp.SheetModel(p)
    a, _ = p.nearest_vertex([1, 0])
    b, _ = p.nearest_vertex([np.cos(np.radians(120)), np.sin(np.radians(120))])
    sim = pp.Simulator(sheet)
    with pytest.raises(PaperpbdError, match=rf"cone: the apex {a} is a constraint point"):
        shape_simulator(sim, "cone", a, b, apex=a)


def test_cylinder_with_a_equal_b_is_an_error_in_a_scene():
    raw = {"pattern": {"generator": "rectangle"},
           "steps": [{"cylinder": {"a": {"near": [0, 0.125]}, "b": {"near": [0, 0.125]}}}]}
    with pytest.raises(pp.SceneError, match=r"steps\[0\].cylinder: a and b are the same vertex"):
        parse_scene(raw, source="s.json")


def test_shaping_across_two_pieces_is_an_error():
    p = pp.patterns.slit_rectangle(1, 1, 6, 6, slits=[(0.5, 0.0, 1.0)])
    sheet = pp.SheetModel(p)
    assert sheet.n_pieces == 2
    a, _ = p.nearest_vertex([0, 0.5])
    b, _ = p.nearest_vertex([1, 0.5])
    with pytest.raises(PaperpbdError, match=r"are on different pieces \(0 and 1\)"):
        shape_simulator(pp.Simulator(sheet), "cylinder", a, b)


def test_shaping_info_reaches_the_metrics():
    raw = {"pattern": {"generator": "rectangle"}, "solver": {"method": "newton"},
           "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                     {"cylinder": {"a": {"near": [0, 0.125]}, "b": {"near": [1, 0.125]},
                                   "distance": 0.5}},
                     {"solve": {"tolerance": 1e-6}}]}
    m = pp.run_scene(parse_scene(raw)).metrics()
    assert m["shapings"][0]["shape"] == "cylinder" and m["max_strain"] < 1e-6

import json
import re

import numpy as np
import pytest

import paperpbd as pp
from paperpbd.errors import SceneError
from paperpbd.scene import parse_scene

EXAMPLE = {"pattern": "strip.obj", "material": {"bend_stiffness": 0.05},
           "solver": {"method": "gs", "iterations": 30},
           "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                     {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.55, 0.125, 0.35],
                               "frames": 40}},
                     {"solve": {"tolerance": 1e-6, "max_iterations": 200000}}]}

GEN = {"generator": "rectangle", "width": 1, "height": 0.25, "nx": 8, "ny": 2}


@pytest.fixture
def strip_file(tmp_path):
    p = pp.patterns.rectangle(1, 0.25, 40, 10)
    pp.write_mesh(tmp_path / "strip.obj", p, pp.SheetModel(p).flat_positions())
    return tmp_path


def test_the_issue_example_parses_as_written(strip_file):
    path = strip_file / "scene.json"
    path.write_text(json.dumps(EXAMPLE))
    scene = pp.load_scene(path)
    assert scene.method == "gs" and scene.iterations == 30 and scene.bend_stiffness == 0.05
    kinds = [k for k, _ in scene.steps]
    assert kinds == ["grab", "drag", "solve"]
    grab = scene.steps[0][1]
    assert [scene.pattern.rest[v].tolist() for v in grab.vertices] == [[0, 0.125], [1, 0.125]]


def test_the_example_runs_with_newton_to_tolerance(strip_file):
    raw = json.loads(json.dumps(EXAMPLE))
    raw["solver"]["method"] = "newton"
    run = pp.run_scene(parse_scene(raw, scene_dir=strip_file))
    m = run.metrics()
    assert m["max_strain"] < 1e-6 and m["max_frame_strain"] < 1e-3
    assert m["max_residual"] < 1e-6 and m["frames"] == 41 and m["solves"][0]["converged"]


def _err(raw, match):
    with pytest.raises(SceneError, match=match):
        parse_scene(raw, source="s.json")


@pytest.mark.parametrize("raw, match", [
    ({"pattern": GEN, "steps": [], "colour": 1}, r"s.json: unknown key 'colour'"),
    ({"steps": []}, r"s.json: missing key 'pattern'"),
    ({"pattern": GEN, "steps": [], "solver": {"method": "magic"}},
     r"solver.method: 'magic' is not one of auto, gs, "),
    ({"pattern": GEN, "steps": [], "solver": {"buckle": "crumple"}},
     r"solver.buckle: 'crumple' is not one of arch, bump"),
    ({"pattern": GEN, "steps": [], "solver": {"iterations": "30"}},
     r"solver.iterations: expected an integer >= 1, got \"30\""),
    ({"pattern": GEN, "steps": [], "material": {"bend_stiffness": -1}},
     r"material.bend_stiffness: must be >= 0"),
    ({"pattern": GEN, "steps": [], "material": {"stiffness": 1}},
     r"material: unknown key 'stiffness'"),
    ({"pattern": GEN, "steps": [{"grab": [99]}]},
     r"steps\[0\].grab\[0\]: vertex 99 is out of range"),
    ({"pattern": GEN, "steps": [{"grab": [{"near": [5, 5]}]}]},
     r"steps\[0\].grab\[0\]: no vertex near \[5.0, 5.0\]"),
    ({"pattern": GEN, "steps": [{"grab": [0]}, {"drag": {"vertex": 1, "to": [0, 0, 1],
                                                          "frames": 3}}]},
     r"steps\[1\].drag.vertex: vertex 1 is not grabbed"),
    ({"pattern": GEN, "steps": [{"grab": [0]}, {"release": [0]},
                                {"drag": {"vertex": 0, "to": [0, 0, 1], "frames": 3}}]},
     r"vertex 0 is not grabbed \(released at steps\[1\].release\)"),
    ({"pattern": GEN, "steps": [{"grab": [0]}, {"drag": {"vertex": 0, "to": [0, 1],
                                                          "frames": 3}}]},
     r"steps\[1\].drag.to: expected a list of 3 numbers"),
    ({"pattern": GEN, "steps": [{"grab": [0]}, {"drag": {"vertex": 0, "to": [0, 0, 1],
                                                          "frames": -1}}]},
     r"steps\[1\].drag.frames: expected an integer >= 0"),
    ({"pattern": GEN, "steps": [{"fly": {}}]}, r"steps\[0\]: unknown step 'fly'"),
    ({"pattern": GEN, "steps": [{"grab": [0], "release": "all"}]},
     r"steps\[0\]: a step is an object with exactly one key"),
    ({"pattern": {"generator": "hexagon"}, "steps": []}, r"pattern.generator: 'hexagon'"),
    ({"pattern": {"generator": "rectangle", "sides": 3}, "steps": []},
     r"pattern: unknown key 'sides'"),
    ({"pattern": {"generator": "rectangle", "nx": 0}, "steps": []},
     r"pattern: generator parameter 'nx' must be a positive integer"),
    ({"pattern": "nothere.obj", "steps": []}, r"pattern: .*nothere.obj: no such file"),
    ({"pattern": GEN, "steps": [], "solver": {"tolerance": float("nan")}},
     r"solver.tolerance: expected a finite number"),
])
def test_malformed_scenes_name_the_key(raw, match):
    _err(raw, match)


def test_invalid_json_names_line_and_column(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"pattern": "x.obj",\n "steps": [}\n')
    with pytest.raises(SceneError, match=r"bad.json:2:\d+: invalid JSON"):
        pp.load_scene(path)


def test_zero_frame_drag_is_a_jump():
    raw = {"pattern": GEN, "solver": {"method": "newton"},
           "steps": [{"grab": [0]}, {"drag": {"vertex": 0, "to": [0, 0, 0.1], "frames": 0}}]}
    run = pp.run_scene(parse_scene(raw))
    assert np.allclose(run.sim.positions[0], [0, 0, 0.1]) and run.sim.frames == 1


def test_release_all_then_grab_again():
    raw = {"pattern": GEN, "solver": {"method": "newton"},
           "steps": [{"grab": [0, 8]}, {"release": "all"}, {"grab": [8]},
                     {"drag": {"vertex": 8, "to": [0.9, 0, 0.2], "frames": 2}}]}
    run = pp.run_scene(parse_scene(raw))
    assert run.sim.control.grabbed.tolist() == [8]
    assert run.metrics()["max_strain"] < 1e-3


def test_an_unconverged_solve_says_why(tmp_path):
    base = {"pattern": {"generator": "rectangle", "width": 1.0, "height": 0.25, "nx": 8,
                        "ny": 2}}
    grab = {"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]}
    capped = pp.run_scene(pp.scene.parse_scene({**base, "steps": [
        grab, {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.5, 0.125, 0.2], "frames": 0,
                        "iterations": 1}},
        {"solve": {"tolerance": 1e-12, "max_iterations": 1}}]}, "s.json", tmp_path))
    s = capped.solves[0]
    assert not s["converged"] and s["reason"] == "the iteration cap (1) was reached"
    assert s["relaid_vertices"] == 0  # at its cap: no stall to lay again
    taut = pp.run_scene(pp.scene.parse_scene({**base, "steps": [
        grab, {"drag": {"vertex": {"near": [1, 0.125]}, "to": [1.5, 0.125, 0.0], "frames": 0}},
        {"solve": {"tolerance": 1e-12, "max_iterations": 5}}]}, "s.json", tmp_path))
    s = taut.solves[0]
    assert not s["converged"] and "farther apart than the paper" in s["reason"]
    # isometric bending of weight 1 against newton's stretch penalty: its equilibrium
    # keeps strain ~1e-4, so a solve to 1e-9 stops once it stops progressing
    floor = pp.run_scene(pp.scene.parse_scene({
        "pattern": {"generator": "rectangle", "width": 1.0, "height": 0.1, "nx": 40, "ny": 4},
        "material": {"bending": "isometric", "isometric_stiffness": 1.0},
        "solver": {"method": "newton"},
        "steps": [{"grab": [{"near": [0, 0.05]}, {"near": [1, 0.05]}]},
                  {"drag": {"vertex": {"near": [1, 0.05]}, "to": [0.8, 0.05, 0.0],
                            "frames": 10}},
                  {"solve": {"tolerance": 1e-9, "max_iterations": 1000}}]},
        "s.json", tmp_path))
    s = floor.solves[0]
    assert not s["converged"] and s["iterations"] < 1000
    assert s["reason"].startswith("the solver stopped making progress after")
    assert s["reason"].endswith("no straight lines of edges to bend along)")


def test_a_solve_that_leaves_the_paper_stretched_says_by_how_much_and_where(tmp_path):
    """A solve that ends with an edge stretched 1% or more (scene.VISIBLE_STRETCH) says
    so, with the worst edge's place on the pattern: paper would tear there (hypar.svg
    with flat faces folded to 0.9 ended at 258% with only the generic cause).  Here a
    strip's end jumps to where the paper reaches, and one Gauss-Seidel sweep of a
    capped solve leaves it stretched (a grab held short is not: the grab gives)."""
    sim_run = pp.run_scene(pp.scene.parse_scene({
        "pattern": {"generator": "rectangle", "width": 1.0, "height": 0.25, "nx": 20, "ny": 4},
        "solver": {"method": "gs", "iterations": 1},
        "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                  {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.3, 0.125, 0.5],
                            "frames": 1}},
                  {"solve": {"tolerance": 1e-6, "max_iterations": 1}}]}, "s.json", tmp_path))
    s = sim_run.solves[0]
    assert not s["converged"] and s["max_strain"] >= pp.scene.VISIBLE_STRETCH, s
    m = re.search(r'the paper is (?:stretched|squeezed) by up to ([\d.e+-]+)% \((\d+) edges? '
                  r'off by 1% or more\), the most near \{"near": \[([-\d.e]+), ([-\d.e]+)\]\}: '
                  r'real paper would tear or crumple there$', s["reason"])
    assert m and s["reason"].startswith("the iteration cap (1) was reached; the paper"), s
    assert float(m.group(1)) == pytest.approx(100 * s["max_strain"], rel=1e-2)
    assert int(m.group(2)) >= 1
    x, y = float(m.group(3)), float(m.group(4))
    assert 0 <= x <= 1 and 0 <= y <= 0.25  # a point of the pattern


def test_a_solve_whose_creases_fight_names_the_crease(tmp_path):
    from tests.test_rigid_fold import MAP_FOLD_SVG

    (tmp_path / "map.svg").write_text(MAP_FOLD_SVG)
    base = {"pattern": {"file": "map.svg", "spacing": 12.0}}
    grab = {"grab": [{"near": [25, 25]}]}
    solve = {"solve": {"tolerance": 1e-6, "max_iterations": 300}}
    fought = pp.run_scene(pp.scene.parse_scene({**base, "steps": [
        grab, {"fold": {"creases": "all", "fraction": 0.5, "frames": 10}}, solve]},
        "s.json", tmp_path))
    s = fought.solves[0]
    assert not s["converged"] and s["iterations"] < 300, s
    m = re.search(r'the crease at \{"near": \[([-\d.e]+), ([-\d.e]+)\]\} is at ([-\d.e]+) '
                  r'degrees, its target (-?90)\b', s["reason"])
    assert s["reason"].startswith("the solver stopped making progress") and m, s["reason"]
    x, y, angle = (float(v) for v in m.groups()[:3])
    assert min(abs(x - 50), abs(y - 50)) < 1e-9  # a point on a crease line
    assert abs(angle - float(m.group(4))) > 10  # and far from its target
    assert "the faces bend instead (hold them flat: the pattern option flat_faces)" \
        in s["reason"]
    # faces held flat do not bend: there the creases give up angle
    held = pp.run_scene(pp.scene.parse_scene({
        "pattern": {**base["pattern"], "flat_faces": True}, "steps": [
            grab, {"fold": {"creases": "all", "fraction": 0.5, "frames": 10}}, solve]},
        "s.json", tmp_path)).solves[0]
    assert not held["converged"] and "once, some creases give up their angle: fold the " \
        "lines in turn" in held["reason"], held["reason"]
    # a solve stopped by its cap says so, and what is left
    capped = pp.run_scene(pp.scene.parse_scene({**base, "steps": [
        grab, {"fold": {"creases": "all", "fraction": 0.5, "frames": 10}},
        {"solve": {"tolerance": 1e-6, "max_iterations": 2}}]}, "s.json", tmp_path))
    assert capped.solves[0]["reason"].startswith(
        "the iteration cap (2) was reached; the creases did not all reach their fold "
        "angles: the crease at {\"near\": ["), capped.solves[0]["reason"]
    # the same lines folded in turn reach their angles: the full line flat, then the
    # other (its two halves together, through the two layers)
    turned = pp.run_scene(pp.scene.parse_scene({**base, "steps": [
        grab, {"fold": {"creases": {"near": [50, 75]}, "angle": 180, "frames": 10}},
        {"fold": {"creases": "all", "angle": 180, "frames": 10}}, solve]},
        "s.json", tmp_path))
    assert turned.solves[0]["converged"], turned.solves[0]


def test_a_solve_that_raises_its_penalty_still_has_its_whole_budget(tmp_path):
    """Newton stiffens its stretch penalty once when it goes flat near the tolerance;
    that pass took one of the solve's iterations and ran no step, so the bundled
    strip_edge_move.json's solve (then capped at 200) ran 199 steps and was reported
    as one that stopped making progress instead of one that reached its cap."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "assets" / "scenes" / "strip_edge_move.json"
    raw = json.loads(path.read_text())
    raw["steps"][-1]["solve"]["max_iterations"] = 200
    run = pp.run_scene(parse_scene(raw, "s.json", path.parent))
    s = run.solves[0]
    assert s["converged"] or (s["iterations"] == 200
                              and s["reason"] == "the iteration cap (200) was reached"), s
    # with its own cap it converges
    assert pp.run_scene(pp.load_scene(path)).solves[0]["converged"]


def test_material_presets_and_the_isometric_bending_option(tmp_path):
    """"paper" sets the stiffness from the preset's thickness and modulus (thicker card
    bends stiffer); "bending": "isometric" replaces the bend links by the quadratic
    energy; a pattern without units needs "length_unit"."""
    from paperpbd.material import PRESETS

    base = {"pattern": {"generator": "rectangle", "width": 100.0, "height": 20.0, "nx": 10,
                        "ny": 2}, "steps": []}
    ks = [parse_scene({**base, "material": {"paper": name, "length_unit": 1e-3}}, "m.json",
                      tmp_path).bend_stiffness for name in ("paper-80", "paper-160", "card-300")]
    assert ks[0] < ks[1] < ks[2]
    assert ks[1] == pytest.approx(PRESETS["paper-160"].bend_stiffness(
        1e-3, 0.25 * np.hypot(100, 20), parse_scene(base, "m.json", tmp_path).sheet))
    iso = parse_scene({**base, "material": {"bending": "isometric", "paper": "card-300",
                                            "length_unit": 1e-3}}, "m.json", tmp_path)
    kind = iso.constraints[-1]
    assert iso.bend_stiffness == 0.0 and kind.name == "isometric"
    assert kind.weight[0] == pytest.approx(PRESETS["card-300"].isometric_stiffness(
        1e-3, iso.sheet))
    with pytest.raises(SceneError, match="material.length_unit: the pattern gives no units"):
        parse_scene({**base, "material": {"paper": "paper-80"}}, "m.json", tmp_path)
    with pytest.raises(SceneError, match="material.paper: 'tissue' is not one of"):
        parse_scene({**base, "material": {"paper": "tissue", "length_unit": 1}}, "m.json",
                    tmp_path)


def test_a_solve_whose_seam_cannot_close_names_the_open_point(tmp_path):
    """A strip's short edges glued while both stay held where they lie, a strip's length
    apart: the seam stays open, and the reason says where."""
    raw = {"pattern": {"generator": "rectangle", "width": 1.0, "height": 0.25, "nx": 8,
                       "ny": 2},
           "steps": [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
                     {"glue": {"seams": [{"a": [{"near": [0, 0]}, {"near": [0, 0.25]}],
                                          "b": [{"near": [1, 0]}, {"near": [1, 0.25]}]}],
                               "frames": 2}},
                     {"solve": {"tolerance": 1e-6, "max_iterations": 200}}]}
    s = pp.run_scene(pp.scene.parse_scene(raw, "s.json", tmp_path)).solves[0]
    assert not s["converged"], s
    m = re.search(r'the seams did not all close: the glued point at \{"near": \[([-\d.e]+), '
                  r'([-\d.e]+)\]\} is ([\d.e+-]+) mean edges from its partner', s["reason"])
    assert m, s["reason"]
    x, y, gap = (float(v) for v in m.groups())
    assert min(abs(x), abs(x - 1)) < 1e-9 and gap > 1.0  # on a glued edge, far open


def test_the_metrics_name_the_frame_budget_in_use(tmp_path):
    """A scene without solver settings runs the Simulator's default frame budget, which
    depends on the method and size (the solver's frame_budget: base.FRAME_ITERATIONS,
    pd.PD_FRAME_ITERATIONS);
    the metrics say which it was, and a scene's own settings override it."""
    from paperpbd.solvers import base, pd

    steps = [{"grab": [{"near": [0, 0.125]}, {"near": [1, 0.125]}]},
             {"drag": {"vertex": {"near": [1, 0.125]}, "to": [0.9, 0.125, 0.1],
                       "frames": 2}}]
    for nx, ny, settings, budget in (
            (20, 5, {}, (base.FRAME_ITERATIONS, base.FRAME_TOLERANCE)),
            (50, 20, {}, (pd.PD_FRAME_ITERATIONS, pd.PD_FRAME_TOLERANCE)),
            (50, 20, {"iterations": 7, "tolerance": 1e-2}, (7, 1e-2))):
        raw = {"pattern": {"generator": "rectangle", "width": 1.0, "height": 0.25,
                           "nx": nx, "ny": ny}, "solver": settings, "steps": steps}
        m = pp.run_scene(parse_scene(raw, "s.json", tmp_path)).metrics()
        assert (m["frame_iterations"], m["frame_tolerance"]) == budget, (nx, m["method"])

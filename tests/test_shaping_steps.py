"""Scene steps cylinder / cone and the drag's shape option: parsing and effects."""

import numpy as np
import pytest

from paperpbd.errors import SceneError
from paperpbd.scene import parse_scene, run_scene

STRIP = {"generator": "rectangle", "width": 1, "height": 0.25, "nx": 20, "ny": 5}
A, B = {"near": [0, 0.125]}, {"near": [1, 0.125]}


def scene(*steps, pattern=STRIP):
    return {"pattern": pattern, "solver": {"method": "newton", "iterations": 5},
            "steps": list(steps)}


@pytest.mark.parametrize("steps, match", [
    ([{"cylinder": {"a": A, "b": B, "variant": "round"}}],
     r"steps\[0\]\.cylinder\.variant: 'round' is not one of exact, paper"),
    ([{"cylinder": {"a": A, "b": B, "side": "up"}}], r"steps\[0\]\.cylinder\.side"),
    ([{"cylinder": {"a": A, "b": B, "apex": A}}], r"unknown key 'apex'"),
    ([{"cone": {"a": A}}], r"steps\[0\]\.cone: missing key 'b'"),
    ([{"cylinder": {"a": A, "b": A}}], r"a and b are the same vertex"),
    ([{"cylinder": {"a": A, "b": B, "distance": -1}}], r"cylinder\.distance: must be >= 0"),
    ([{"cylinder": {"a": A, "b": B, "frames": 5}}], r"cylinder\.a: vertex \d+ is not grabbed"),
    ([{"grab": [A, B, {"near": [0.5, 0]}]},
      {"drag": {"vertex": B, "to": [0, 0, 0], "frames": 2, "shape": "cylinder"}}],
     r"drag\.shape: with 2 other grabbed vertices the partner is ambiguous"),
    ([{"grab": [A, B]},
      {"drag": {"vertex": B, "to": [0, 0, 0], "frames": 2, "shape": "roll"}}],
     r"drag\.shape\.kind: 'roll' is not one of cylinder, cone, auto"),
])
def test_bad_shaping_steps_name_the_key(steps, match):
    with pytest.raises(SceneError, match=match):
        parse_scene(scene(*steps), source="s.json")


def test_cylinder_step_writes_the_roll_and_moves_the_grabbed_targets():
    raw = scene({"grab": [A, B]},
                {"cylinder": {"a": A, "b": B, "distance": 0.4, "variant": "exact"}})
    run = run_scene(parse_scene(raw))
    sim = run.sim
    a, b = sim.control.grabbed
    assert np.linalg.norm(sim.control.targets[1] - sim.control.targets[0]) == pytest.approx(0.4)
    assert np.linalg.norm(sim.positions[a] - sim.positions[b]) == pytest.approx(0.4)
    assert sim.max_strain() < 1e-12
    assert np.ptp(sim.positions[:, 2]) > 0.1  # it rolled out of the plane


def test_auto_drag_picks_the_cone_for_sector_corners():
    corner = [float(np.cos(np.radians(100))), float(np.sin(np.radians(100)))]
    raw = scene({"grab": [{"near": [1, 0]}, {"near": corner}]},
                {"drag": {"vertex": {"near": corner}, "to": [1, 0, 0], "frames": 3,
                          "shape": "auto"}},
                pattern={"generator": "sector", "radius": 1, "angle": 100, "n_radial": 6})
    sc = parse_scene(raw)
    assert sc.steps[1][1].shape.kind == "cone" and sc.steps[1][1].shape.requested == "auto"
    run = run_scene(sc)
    a, b = run.sim.control.grabbed
    assert np.linalg.norm(run.sim.positions[a] - run.sim.positions[b]) < 1e-9
    assert run.sim.max_strain() < 1e-9


def test_shaped_drag_frames_follow_the_exact_roll():
    raw = scene({"grab": [A, B]},
                {"drag": {"vertex": B, "to": [0.5, 0.125, 0], "frames": 4,
                          "shape": {"kind": "cylinder", "partner": A}}})
    strains = []
    run_scene(parse_scene(raw), on_frame=lambda sim: strains.append(sim.max_strain()))
    assert len(strains) == 4 and max(strains) < 1e-12


def test_the_issue_spellings_run_as_written():
    cyl = {"cylinder": {"a": {"near": [0, 0.15]}, "b": {"near": [1, 0.15]},
                        "distance": 0.0, "variant": "exact"}}
    strip = {"generator": "rectangle", "width": 1, "height": 0.25, "nx": 40, "ny": 10}
    run = run_scene(parse_scene(scene(cyl, pattern=strip)))
    info = run.scene.steps[0][1].infos[0]
    assert info["mode"] == "placed" and info["chord"] < 1e-12
    assert run.sim.max_strain() < 1e-12
    corner = [float(np.cos(np.radians(150))), float(np.sin(np.radians(150)))]
    con = {"cone": {"a": {"near": [1, 0]}, "b": {"near": corner}, "distance": 0.0,
                    "variant": "exact", "apex": {"near": [0, 0]}}}
    run = run_scene(parse_scene(scene(con, pattern={"generator": "sector", "radius": 1,
                                                    "angle": 150, "n_radial": 6})))
    info = run.scene.steps[0][1].infos[0]
    assert info["apex_search"]["rule"] == "given" and info["apex_search"]["valid"]
    assert info["radius"] == pytest.approx(np.radians(150) / (2 * np.pi))
    assert run.sim.max_strain() < 1e-12

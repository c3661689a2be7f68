"""A fold step's rigid motion (shaping/rigid_fold.py): where the creases it turns cut the
sheet into a tree of flat regions, each frame starts from every region turned about its
line, exactly; elsewhere (regions in a loop, grabs on two regions) there is none."""

import numpy as np
import pytest

import paperpbd as pp
from paperpbd.metrics import dihedral_angles
from paperpbd.scene import parse_scene
from paperpbd.shaping import rigid_fold

# a map fold's vertex (Origami Simulator's colours): a valley line across the square,
# the other line valley on its left half and mountain on its right.  Each line folds
# alone; at once no folded state has all four creases at 90 degrees.
MAP_FOLD_SVG = """<svg xmlns="http://www.w3.org/2000/svg" width="100px" height="100px"
 viewBox="0 0 100 100">
<path d="M0,0 H100 V100 H0 Z" fill="none" stroke="#000000"/>
<path d="M50,0 V100 M0,50 H50" fill="none" stroke="#0000FF"/>
<path d="M50,50 H100" fill="none" stroke="#FF0000"/>
</svg>"""

VERTICAL = {"near": [50, 75]}  # the valley line x = 50 (rest y up: the SVG's y flipped)


def run(tmp_path, *steps, grab=({"near": [25, 25]},)):
    (tmp_path / "map.svg").write_text(MAP_FOLD_SVG)
    raw = {"pattern": {"file": "map.svg", "spacing": 12.0},
           "steps": [{"grab": list(grab)}, *steps]}
    return pp.run_scene(parse_scene(raw, "s.json", tmp_path))


def face_bend_deg(sim) -> float:
    """Largest angle between neighbouring triangles across an edge that is no crease."""
    crease = {tuple(e) for e in np.sort(sim.model.row("crease").verts[:, :2], 1).tolist()}
    plain = np.array([tuple(e) not in crease for e in np.sort(sim.sheet.edges, 1).tolist()])
    return float(np.degrees(np.nanmax(dihedral_angles(sim.sheet, sim.positions)[plain])))


def test_one_line_folds_as_a_rigid_flap(tmp_path, monkeypatch):
    done = run(tmp_path, {"fold": {"creases": VERTICAL, "angle": 90, "frames": 10}})
    sim = done.sim
    r = sim.sheet.rest
    # the held half stays, the other turns up (a valley: towards the printed side, +z)
    want = np.where((r[:, 0] > 50)[:, None],
                    np.column_stack([np.full(len(r), 50.0), r[:, 1], r[:, 0] - 50]),
                    np.column_stack([r, np.zeros(len(r))]))
    assert np.abs(sim.positions - want).max() < 1e-9 * sim.sheet.size
    assert sim.residual() < 1e-12 and done.sim.total_iterations == 0
    # without it, frames that continue the last frame's motion of each region (what a
    # crease pattern whose regions form loops gets) bend the faces 1.9 degrees (a solve
    # to 1e-6 then takes 5 steps) ...
    monkeypatch.setattr(rigid_fold, "plan", lambda *args: None)
    fold = {"fold": {"creases": VERTICAL, "angle": 90, "frames": 10}}
    continued = run(tmp_path, fold)
    assert face_bend_deg(continued.sim) < 3.0 and continued.sim.residual() < 1e-3
    # ... and Gauss-Newton's frames from where the last one ended bend them 22 degrees
    # next to the crease (a solve to 1e-6 takes 1442 steps to take that out)
    monkeypatch.setattr(rigid_fold.RegionMotion, "continued", lambda *args: None)
    bent = run(tmp_path, fold)
    assert face_bend_deg(bent.sim) > 5.0 and bent.sim.residual() > 1e-4


def test_a_line_folded_flat_then_the_other_through_both_layers(tmp_path):
    """Folded flat, the sheet is flat again but not a fresh sheet: no bump, no arch (its
    layers face both ways); the second line's halves, a valley and a mountain, lie on
    one line in space and turn together."""
    flat = run(tmp_path, {"fold": {"creases": VERTICAL, "angle": 180, "frames": 10}})
    assert np.ptp(flat.sim.positions[:, 2]) < 1e-12 * flat.sim.sheet.size
    both = run(tmp_path, {"fold": {"creases": VERTICAL, "angle": 180, "frames": 10}},
               {"fold": {"creases": "all", "angle": 180, "frames": 10}},
               {"solve": {"tolerance": 1e-9, "max_iterations": 100}})
    assert both.solves[0]["converged"] and both.sim.total_iterations == 0
    assert both.sim.residual() < 1e-12 and face_bend_deg(both.sim) < 1e-6
    # four layers on the held quadrant
    r, x = both.sim.sheet.rest, both.sim.positions
    assert np.allclose(x[:, :2], np.minimum(r, 100 - r), atol=1e-9)


@pytest.mark.parametrize("grab, creases, why", [
    (({"near": [25, 25]},), "all", "four regions in a loop"),
    (({"near": [25, 25]}, {"near": [75, 25]}), VERTICAL, "a grab on each side"),
])
def test_no_motion_where_it_is_not_one(tmp_path, grab, creases, why):
    (tmp_path / "map.svg").write_text(MAP_FOLD_SVG)
    scene = parse_scene({"pattern": {"file": "map.svg", "spacing": 12.0},
                         "steps": [{"grab": list(grab)},
                                   {"fold": {"creases": creases, "angle": 90}}]},
                        "s.json", tmp_path)
    done = pp.run_scene(parse_scene({"pattern": {"file": "map.svg", "spacing": 12.0},
                                     "steps": [{"grab": list(grab)}]}, "s.json", tmp_path))
    rows = scene.steps[1][1].rows
    sim = done.sim
    assert rigid_fold.plan(sim.sheet, sim.model.row("crease"), rows,
                           sim.control.grabbed) is None, why


def test_region_motion_continues_each_regions_turn(tmp_path):
    """Loops (every line of the map fold turning): each quadrant's rigid motion over the
    last frame, applied once more; a vertex on a crease gets the mean of its regions'."""
    (tmp_path / "map.svg").write_text(MAP_FOLD_SVG)
    sim = pp.run_scene(parse_scene({"pattern": {"file": "map.svg", "spacing": 12.0},
                                    "steps": []}, "s.json", tmp_path)).sim
    crease = sim.model.row("crease")
    motion = rigid_fold.RegionMotion(sim.sheet, crease, np.arange(len(crease)))
    x0 = sim.positions.copy()

    def turned(angle):  # the whole sheet about the axis (1, 2, 2) / 3 through (10, 0, 0)
        u = np.array([1.0, 2.0, 2.0]) / 3.0
        k = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        rot = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
        return (x0 - [10, 0, 0]) @ rot.T + [10, 0, 0]

    assert np.abs(motion.continued(turned(0.1), turned(0.25)) - turned(0.4)).max() < 1e-9
    # the right half turned up about x = 50 by 10 then 20 degrees: 30 next, and the
    # vertices on the line stay on it
    r = sim.sheet.rest
    right = r[:, 0] > 50 + 1e-9

    def flap(deg):
        a = np.radians(deg)
        x = x0.copy()
        x[right, 0] = 50 + (r[right, 0] - 50) * np.cos(a)
        x[right, 2] = (r[right, 0] - 50) * np.sin(a)
        return x

    assert np.abs(motion.continued(flap(10), flap(20)) - flap(30)).max() < 1e-9


def test_a_continued_motion_that_strays_from_the_targets_is_not_used(tmp_path, monkeypatch):
    """Regions that do not move rigidly (hypar.svg's twisting strips) were carried into a
    strain that grew frame by frame: a frame takes the continued motion only where it
    brings the sheet nearer the frame's targets."""
    fold = {"fold": {"creases": "all", "fraction": 0.5, "frames": 6, "iterations": 5}}
    monkeypatch.setattr(rigid_fold.RegionMotion, "continued", lambda self, a, b: None)
    plain = run(tmp_path, fold).sim.positions
    monkeypatch.setattr(rigid_fold.RegionMotion, "continued", lambda self, a, b: 5.0 * b)
    stretched = run(tmp_path, fold).sim.positions
    assert np.array_equal(plain, stretched)


def test_pd_frames_of_a_fold_no_folded_state_meets_stay_near_paper(tmp_path):
    """The map-fold vertex, faces held flat, every line to 90 degrees at once: no folded
    state has all four there.  On a sheet for PD's frames (1146 vertices), PD's minimum
    trades the folds' error against stretch; frames that end stretched past NOT_PAPER
    lower the folds' PD weight, so the creases give up angle instead (with a fixed
    weight the strain grew every frame, to 0.22 in the tenth)."""
    from paperpbd.solvers import pd

    (tmp_path / "map.svg").write_text(MAP_FOLD_SVG)
    raw = {"pattern": {"file": "map.svg", "spacing": 4.0, "flat_faces": True},
           "steps": [{"grab": [{"near": [25, 25]}]},
                     {"fold": {"creases": "all", "fraction": 0.5, "frames": 10}}]}
    strain = []
    done = pp.run_scene(parse_scene(raw, "s.json", tmp_path),
                        lambda sim: strain.append(sim.max_strain()))
    assert done.sim.sheet.n_vertices > 1000 and done.sim.method == "hybrid"
    assert max(strain) < 3 * pd.NOT_PAPER  # 1.9e-2, the frame before the first change
    assert strain[-1] < 2 * pd.NOT_PAPER  # 1.0e-2
    assert done.sim.solver.pd.fold_scale < 1.0

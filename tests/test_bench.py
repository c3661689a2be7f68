"""The benchmark's own logic: a tiny problem runs through every paperpbd method, and
the targets table says met or missed from the figures it is given."""

import math

import numpy as np
import pytest
from bench import cases, report, runner
from bench.methods import PaperpbdMethod


def test_tiny_drag_and_relax_run_for_each_method_through_the_simulator():
    for name in ("gs", "newton", "hybrid", "auto"):
        m = PaperpbdMethod(name)
        for build in cases.DRAG_CASES.values():
            p = build("warmup", cases.DRAG_FRAMES, 5)
            r = runner.run_drag(m, p, m.budgets[0], cap=1e9)  # no cap: a cold JIT may take 30 s
            assert r["frames_run"] == 5 and math.isfinite(r["max_strain"])
            assert len(r["frame_s"]) == 5 and r["case"] == p.case
            assert r["median_frame_s"] <= r["p90_frame_s"] <= r["max_frame_s"]
            assert r["frames_over"] == sum(s > 1e-3 for s in r["frame_strain"])
            # the run went through the Simulator: its grabbed vertices are on the targets
            np.testing.assert_allclose(m.positions()[p.grabbed], p.targets(5), atol=1e-12)
        r = runner.run_relax(m, cases.relax("warmup"), cap=0.5)
        assert r["best_strain"] < r["trajectory"][0][2]  # it relaxed


def test_a_frame_whose_grab_slipped_counts_as_over():
    stats = runner.frame_stats([0.01, 0.01, 0.01], [5e-4, 5e-4, 2e-3], [0.0, 1e-6, 0.0])
    assert stats["frames_over"] == 2 and stats["max_grab_miss"] == 1e-6
    p = cases.drag("warmup", run_frames=1, points=True)
    x = p.start.copy()
    x[p.grabbed] = p.targets(1)
    assert runner.grab_miss(p, x, p.targets(1)) == 0.0
    x[p.grabbed[0], 2] += 0.01 * p.sheet.size
    assert runner.grab_miss(p, x, p.targets(1)) == pytest.approx(0.01)


def test_point_drag_grabs_one_vertex_at_each_short_end_and_moves_one():
    p = cases.drag("1k", irregular=True, points=True)
    assert len(p.grabbed) == 2 and len(p.moving) == 1
    rest = p.sheet.rest[p.grabbed]
    np.testing.assert_allclose(np.sort(rest[:, 0]), [0.0, 1.0])
    np.testing.assert_allclose(rest[:, 1], [0.125, 0.125])
    moved = p.grabbed[p.moving[0]]
    assert p.sheet.rest[moved, 0] == 1.0
    np.testing.assert_allclose(p.targets(p.frames)[p.moving[0]], [0.2, 0.125, 0.0], atol=1e-12)


@pytest.mark.parametrize("name", sorted(cases.PIECES))
def test_a_piece_drag_carries_one_of_two_seeded_grabs_on_a_triangle_mesh(name):
    p = cases.piece_drag(name, "1k", seed=3)
    again = cases.piece_drag(name, "1k", seed=3)
    other = cases.piece_drag(name, "1k", seed=4)
    assert 0.75 * 1000 <= p.n_vertices <= 1.25 * 1000
    np.testing.assert_array_equal(p.grabbed, again.grabbed)
    assert not np.array_equal(p.grabbed, other.grabbed)
    rest = p.sheet.rest[p.grabbed]
    assert np.linalg.norm(rest[0] - rest[1]) >= 0.4 * p.sheet.size
    assert len(p.grabbed) == 2 and len(p.moving) == 1
    held = 1 - p.moving[0]
    start = p.start[p.grabbed]
    for f in (1, p.frames // 2, p.frames):
        np.testing.assert_array_equal(p.targets(f)[held], start[held])
    end = p.targets(p.frames)[p.moving[0]]
    d = start[p.moving[0]] - start[held]
    np.testing.assert_allclose(end[:2], start[held, :2] + 0.65 * d[:2], atol=1e-12)
    assert end[2] == pytest.approx(cases.PIECE_RISE * p.sheet.size)
    # halfway it swings off the line between the grabs
    mid = p.targets(p.frames // 2)[p.moving[0], :2] - start[held, :2]
    off = abs(mid[0] * d[1] - mid[1] * d[0]) / np.linalg.norm(d[:2])
    assert off == pytest.approx(cases.PIECE_SWING * p.sheet.size)


def test_jittered_rectangle_is_irregular_with_the_exact_outline():
    pat = cases.jittered_rectangle(1.0, 0.25, 20, 5)
    again = cases.jittered_rectangle(1.0, 0.25, 20, 5)
    np.testing.assert_array_equal(pat.rest, again.rest)  # seeded
    assert pat.n_vertices == 21 * 6  # every point is used
    np.testing.assert_allclose(pat.area(), 0.25, rtol=1e-12)  # no hole, no overlap
    np.testing.assert_allclose(pat.rest.min(0), [0, 0], atol=1e-15)
    np.testing.assert_allclose(pat.rest.max(0), [1, 0.25], atol=1e-15)
    sheet = pp_sheet(pat)
    lengths = sheet.edge_rest_length
    assert lengths.max() / lengths.min() > 2.0  # irregular, unlike the 0.05 grid
    assert np.isclose(pat.rest[:, 1] % 0.05, 0).mean() < 0.5


def pp_sheet(pattern):
    from paperpbd.sheet import SheetModel

    return SheetModel(pattern)


def test_shaped_delaunay_cone_solves_with_newton_and_reports_time_to_tolerance():
    from bench.shape import TOLERANCE, run_shape

    r = run_shape("cone", "warmup", "newton", True, cap=20.0, mesh="delaunay")
    assert r["converged"] and r["max_strain"] < TOLERANCE
    assert r["rms_shape_error"] < 0.05 and r["time_s"] >= r["shaping_s"]


def test_tolerance_run_stops_frames_at_the_tolerance():
    m = PaperpbdMethod("hybrid")
    r = runner.run_drag(m, cases.drag("warmup", run_frames=5), 1000, cap=1e9, tolerance=1e-3)
    assert r["budget"] == "1000 @ 0.001"
    assert max(r["frame_strain"]) < 1e-3


def _drag(size, budget, t, strain):
    return {"method": "hybrid", "size": size, "budget": budget, "median_frame_s": t,
            "max_strain": strain, "frames_run": 120, "frames": 120}


def test_targets_say_met_and_missed_from_the_figures():
    results = {
        "drag": [_drag("10k", 3, 0.005, 2e-3), _drag("10k", 10, 0.020, 5e-4),
                 _drag("100k", 3, 0.050, 8e-4)],
        "relax": [{"method": "hybrid", "size": "10k", "n_vertices": 10000,
                   "time_to_0.001": 0.2, "time_to_1e-05": None, "best_strain": 3e-5,
                   "total_s": 15.0},
                  {"method": "hybrid", "size": "1k", "n_vertices": 1000,
                   "time_to_0.001": 0.02, "time_to_1e-05": 0.1, "best_strain": 1e-7,
                   "total_s": 0.2}]}
    rows = report.targets(results, "hybrid")
    text = "\n".join(rows)
    drag10 = next(r for r in rows if r.startswith("| drag 10k"))
    assert "20.0 ms" in drag10 and drag10.endswith("missed |")  # under 1e-3 only at 20 ms
    assert next(r for r in rows if r.startswith("| drag 100k")).endswith("met |")
    assert "| relax 10k: max strain < 0.001 within 0.5 s | 200.0 ms | met |" in text
    assert "never; lowest 3.0e-05" in text
    growth = next(r for r in rows if r.startswith("| growth"))
    assert f"N^{np.log(10) / np.log(10):.2f}" in growth and growth.endswith("met |")


def test_the_100k_tables_say_met_and_missed_from_the_figures():
    """bench/shape.py's table judges its median run against TARGET_S (all runs
    converged), bench/meshes.py's rows their median frame and frames over 1e-3."""
    from bench import meshes, shape

    run = {"shape": "cone", "mesh": "delaunay", "size": "100k", "n_vertices": 97672,
           "method": "auto", "converged": True, "iterations": 13, "max_strain": 7e-7,
           "rms_shape_error": 1e-5, "max_shape_error": 9e-5}
    times = [{**run, "time_s": t} for t in (8.3, 12.0, 9.9)]
    assert shape.table(times, shape.TARGET_S["100k"]).endswith(
        "median 9.90 s over 3 runs, **met**.")
    slow = [{**run, "time_s": t} for t in (8.3, 12.0, 10.1)]
    assert "median 10.10 s over 3 runs, **missed**." in shape.table(slow, 10.0)
    unconverged = [{**times[0], "converged": False}, *times[1:]]
    assert "**missed**" in shape.table(unconverged, 10.0)
    assert "Target" not in shape.table(times, None)
    row = {"case": "point-drag", "size": "100k", "median_frame_s": 0.09, "frames_over": 0}
    assert meshes.target(row) == "< 100 ms: met"
    assert meshes.target({**row, "frames_over": 1}) == "< 100 ms: missed"
    assert meshes.target({**row, "median_frame_s": 0.3}) == "< 100 ms: missed"
    assert meshes.target({**row, "case": "drag-irregular", "size": "10k"}) == "< 10 ms: missed"
    assert meshes.target({**row, "size": "1k"}) == "-"


def test_results_json_is_compacted():
    traj = [(0.001 * k, k, 1.0 / (k + 1)) for k in range(5000)]
    results = {"drag": [], "relax": [{"method": "hybrid", "trajectory": traj,
                                      "best_strain": 1.0 / 5000}], "x": 1.23456789}
    c = report.compact(results)
    got = c["relax"][0]["trajectory"]
    assert len(got) <= report.JSON_TRAJECTORY_POINTS
    assert list(got[0]) == [0.0, 0, 1.0] and got[-1][1] == 4999
    assert c["x"] == 1.23457
    assert len(results["relax"][0]["trajectory"]) == 5000  # the results are not changed


def test_a_target_whose_runs_all_hit_the_cap_is_missed_not_dropped():
    capped = dict(_drag("10k", 3, 0.02, 0.1), case="point-drag", frames_run=38)
    rows = report.targets({"drag": [capped], "relax": []}, "hybrid")
    row = next(r for r in rows if r.startswith("| point-drag 10k"))
    assert "no run finished its frames" in row and "38/120" in row and row.endswith("missed |")


def test_the_isometric_point_drag_is_the_point_drag_of_a_paper_preset():
    from paperpbd.material import PRESETS

    p = cases.DRAG_CASES["point-drag-isometric"]("1k", cases.DRAG_FRAMES, 3)
    q = cases.DRAG_CASES["point-drag"]("1k", cases.DRAG_FRAMES, 3)
    np.testing.assert_array_equal(p.grabbed, q.grabbed)
    np.testing.assert_array_equal(p.targets(3), q.targets(3))
    assert p.case == "point-drag-isometric" and q.isometric is None
    weight = PRESETS[cases.ISOMETRIC_PAPER].isometric_stiffness(cases.ISOMETRIC_STRIP_METRES,
                                                                 p.sheet)
    assert p.isometric == weight and p.bend_stiffness == 0.0
    r = runner.run_drag(PaperpbdMethod("auto"), p, 30, cap=1e9)
    # a few frames of a small drag: the sheet bends, nothing folds
    assert 0.0 < r["final_max_dihedral_deg"] < 10.0


def test_the_drag_table_gives_each_runs_final_max_dihedral():
    results = {"settings": {"sizes": ["10k"]},
               "drag": [dict(_drag("10k", 3, 0.02, 5e-4), final_max_dihedral_deg=86.4)]}
    assert "; 86 deg |" in report.drag_table(results)


@pytest.mark.parametrize("scenario, frames", [("one-lift", 40), ("two-lift", 60),
                                              ("three-pinch", 60), ("regrab", 60),
                                              ("jump", 5)])
def test_a_user_like_session_runs_its_frames_and_solve_through_the_simulator(scenario, frames):
    """bench/sessions.py on a small blob (Gauss-Newton's frames): each scenario plays its
    frames, holds its grabs and solves to 1e-6."""
    from bench import sessions

    r = sessions.run("blob", scenario, 0, vertices=400)
    assert r["frames"] == frames and r["frames_over"] == 0
    assert r["max_strain"] <= 1e-3 and r["solved_strain"] < sessions.TOLERANCE
    assert r["median_frame_s"] <= r["max_frame_s"] <= r["all_s"]
    assert 0.0 <= r["worst_angle_deg"] <= 180.0
    assert "| blob | " + scenario in sessions.table([r])


def test_a_session_runs_on_paper_bent_by_the_isometric_energy():
    from bench import sessions

    r = sessions.run("blob", "two-lift", 0, vertices=400, isometric=0.1)
    assert r["frames_over"] == 0 and r["solved_strain"] < sessions.TOLERANCE
    assert 0.0 < r["worst_angle_deg"] < 180.0

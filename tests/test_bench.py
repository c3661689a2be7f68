"""The benchmark's own logic: a tiny problem runs through every paperpbd method, and
the targets table says met or missed from the figures it is given."""

import math

import numpy as np
from bench import cases, report, runner
from bench.methods import PaperpbdMethod


def test_tiny_drag_and_relax_run_for_each_solver():
    for name in ("gs", "newton", "hybrid"):
        m = PaperpbdMethod(name)
        r = runner.run_drag(m, cases.drag("warmup", run_frames=5), m.budgets[0], cap=30.0)
        assert r["frames_run"] == 5 and math.isfinite(r["max_strain"])
        assert len(r["frame_s"]) == 5
        r = runner.run_relax(m, cases.relax("warmup"), cap=0.5)
        assert r["best_strain"] < r["trajectory"][0][2]  # it relaxed


def test_tolerance_run_stops_frames_at_the_tolerance():
    m = PaperpbdMethod("hybrid")
    r = runner.run_drag(m, cases.drag("warmup", run_frames=5), 200, cap=30.0, tolerance=1e-3)
    assert r["budget"] == "200 @ 0.001"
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
    rows = report.targets(results)
    text = "\n".join(rows)
    drag10 = next(r for r in rows if r.startswith("| drag 10k"))
    assert "20.0 ms" in drag10 and drag10.endswith("missed |")  # under 1e-3 only at 20 ms
    assert next(r for r in rows if r.startswith("| drag 100k")).endswith("met |")
    assert "| relax 10k: max strain < 0.001 within 0.5 s | 200.0 ms | met |" in text
    assert "never; lowest 3.0e-05" in text
    growth = next(r for r in rows if r.startswith("| growth"))
    assert f"N^{np.log(10) / np.log(10):.2f}" in growth and growth.endswith("met |")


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

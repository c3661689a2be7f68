"""Run every case for every method, one after the other in one process.

Timing: only the method's own work is timed (``frame`` / ``relax`` calls); strain is
measured outside the timed region.  Numba kernels are warmed on a small problem first.
Drag figures are medians over the frames run; relax figures are the first checkpoint
at which a strain level is reached, so they are upper bounds (checkpoints grow by
the method's chunk factor; Gauss-Newton methods are checked every iteration).
"""

from __future__ import annotations

import math
import platform
import subprocess
import time
from collections.abc import Callable

import numpy as np

from bench import cases
from bench.methods import Method, PaperpbdMethod, all_methods
from paperpbd.solvers import kernels

LEVELS = (1e-3, 1e-5)

SETTINGS = {
    # sizes, drag budgets per method (how many of each method's list), caps in seconds
    # quick: the first third of the drag (40 of 120 frames, same per-frame motion)
    # tolerance_cap: solver seconds for a drag run to a tolerance (one slow frame, where
    # the flat strip first buckles, takes seconds at 100k)
    "quick": {"sizes": ["1k", "10k"], "n_budgets": 2, "drag_cap": 1.5, "relax_cap": 3.0,
              "tolerance_cap": 10.0,
              "drag_frames": cases.DRAG_FRAMES, "quick_frames": 40, "shape_sizes": ["1k"],
              "shape_cap": 2.0},
    "full": {"sizes": ["1k", "10k", "100k"], "n_budgets": 3, "drag_cap": 6.0,
             "tolerance_cap": 60.0,
             "relax_cap": 15.0, "drag_frames": cases.DRAG_FRAMES, "shape_sizes": ["1k", "10k"],
             "shape_cap": 5.0},
}
#: relax stops once max strain is below this
RELAX_STOP = 1e-6


def strain_of(problem: cases.Problem, x: np.ndarray) -> float:
    s = problem.sheet
    return float(kernels.max_strain(np.ascontiguousarray(x, dtype=np.float64), s.edges,
                                    s.edge_rest_length))


def run_drag(method: Method, problem: cases.Problem, budget: int, cap: float,
             tolerance: float = 0.0) -> dict:
    method.prepare(problem)
    times, strains = [], []
    for f in range(1, problem.frames + 1):
        targets = problem.targets(f)
        t0 = time.perf_counter()
        if tolerance > 0:
            method.frame(targets, budget, tolerance)
        else:
            method.frame(targets, budget)
        times.append(time.perf_counter() - t0)
        strains.append(strain_of(problem, method.positions()))
        if not math.isfinite(strains[-1]) or sum(times) > cap:
            break
    finite = all(math.isfinite(s) for s in strains)
    label = f"{budget} @ {tolerance:g}" if tolerance > 0 else budget
    return {"method": method.name, "budget": label, "frames_run": len(times),
            "frames": problem.frames, "median_frame_s": float(np.median(times)),
            "max_strain": float(max(strains)) if finite else float("nan"),
            "median_strain": float(np.median(strains)) if finite else float("nan"),
            "frame_s": times, "frame_strain": strains}


def run_relax(method: Method, problem: cases.Problem, cap: float) -> dict:
    method.prepare(problem)
    t, iters = 0.0, 0
    chunk = float(method.relax_chunk)
    traj = [(0.0, 0, strain_of(problem, method.positions()))]
    last = 0.0
    # stop before a chunk that would run far past the cap (chunks grow geometrically)
    while t < cap and t + last * method.relax_growth <= 1.5 * cap:
        n = max(1, int(round(chunk)))
        t0 = time.perf_counter()
        method.relax(n)
        last = time.perf_counter() - t0
        t += last
        iters += n
        s = strain_of(problem, method.positions())
        traj.append((t, iters, s))
        if not math.isfinite(s) or s < RELAX_STOP:
            break
        chunk *= method.relax_growth
    finite = [p for p in traj if math.isfinite(p[2])]
    out = {"method": method.name, "trajectory": traj, "cap_s": cap,
           "best_strain": min(p[2] for p in finite), "total_s": t, "iterations": iters}
    for level in LEVELS:
        hit = [p[0] for p in finite if p[2] <= level]
        out[f"time_to_{level:g}"] = hit[0] if hit else None
    return out


def machine() -> dict:
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        lscpu = ""
    import numba
    import scipy

    return {"lscpu": "\n".join(lscpu.splitlines()[:12]), "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__,
            "numba_threads": numba.get_num_threads(), "date": time.strftime("%Y-%m-%d %H:%M UTC",
                                                                             time.gmtime())}


def warm_up(methods: list[Method]) -> None:
    """Compile every numba kernel before anything is timed."""
    for m in methods:
        for case in ("drag", "relax"):
            p = cases.CASES[case]("warmup")
            if case == "drag":
                run_drag(m, p, m.budgets[0], cap=1.0)
            else:
                run_relax(m, p, cap=0.5)


def run_bench(quick: bool = False, methods: list[str] | None = None,
              sizes: list[str] | None = None, cases_wanted: list[str] | None = None,
              relax_cap: float | None = None, log: Callable[[str], None] = print) -> dict:
    cfg = dict(SETTINGS["quick" if quick else "full"])
    if sizes:
        cfg["sizes"] = sizes
    if relax_cap is not None:
        cfg["relax_cap"] = relax_cap
    wanted = cases_wanted or ["drag", "relax", "shape"]
    ms, skipped = all_methods(methods)
    for line in skipped:
        log(line)
    results = {"settings": cfg, "machine": machine(), "skipped": skipped, "drag": [],
               "relax": [], "shape": [], "quick": quick}
    t_start = time.perf_counter()
    log("warming up the JIT ...")
    warm_up(ms)
    # scipy's least_squares needs ~6 s a frame at 10k: the quick run keeps it to 1k
    if quick:
        for m in ms:
            if m.name == "scipy-lsq":
                m.sizes = ("1k",)
    if "shape" in wanted and not cases.shape_available():
        line = "shape: skipped (needs Simulator.cylinder / Simulator.cone from the shaping issue)"
        skipped.append(line)
        log(line)
    for size in cfg["sizes"]:
        if "drag" in wanted:
            problem = cases.drag(size, cfg["drag_frames"], cfg.get("quick_frames"))
            for m in ms:
                if size not in m.sizes:
                    skipped.append(f"drag {size} {m.name}: not run at this size")
                    continue
                slow = False
                runs = [(b, 0.0) for b in m.budgets[: cfg["n_budgets"]]] + list(m.tolerance_runs)
                for budget, tolerance in runs:
                    if slow and not tolerance:  # a smaller budget already exceeded the cap
                        skipped.append(f"drag {size} {m.name} budget {budget}: not run (a "
                                       "smaller budget already exceeded the cap in one frame)")
                        continue
                    cap = cfg["tolerance_cap"] if tolerance else cfg["drag_cap"]
                    r = run_drag(m, problem, budget, cap, tolerance)
                    slow = r["median_frame_s"] > cfg["drag_cap"]
                    r.update(size=size, n_vertices=problem.n_vertices)
                    results["drag"].append(r)
                    log(f"drag  {size:>4} {m.name:>10} budget {r['budget']!s:>10}: median frame "
                        f"{1e3 * r['median_frame_s']:9.2f} ms, max strain {r['max_strain']:.2e}"
                        f" ({r['frames_run']}/{r['frames']} frames)")
        if "relax" in wanted:
            problem = cases.relax(size)
            for m in ms:
                if size not in m.sizes:
                    skipped.append(f"relax {size} {m.name}: not run at this size")
                    continue
                r = run_relax(m, problem, cfg["relax_cap"])
                r.update(size=size, n_vertices=problem.n_vertices)
                results["relax"].append(r)
                t3, t5 = r["time_to_0.001"], r["time_to_1e-05"]
                log(f"relax {size:>4} {m.name:>10}: to 1e-3 {_fmt_s(t3)}, to 1e-5 {_fmt_s(t5)},"
                    f" best {r['best_strain']:.2e} in {r['total_s']:.2f} s")
    if "shape" in wanted and cases.shape_available():
        from bench.shape import SHAPES, run_shape

        solvers = [m.name for m in ms if isinstance(m, PaperpbdMethod)]
        for size in [s for s in cfg["shape_sizes"] if s in cfg["sizes"]]:
            for kind in SHAPES:
                for name in solvers:
                    for shaped in (True, False):
                        r = run_shape(kind, size, name, shaped, cfg["shape_cap"])
                        results["shape"].append(r)
                        log(f"shape {size:>4} {kind:>8} {name:>10} "
                            f"{'shaped' if shaped else 'unshaped':>8}: {r['time_s']:.3f} s, "
                            f"max strain {r['max_strain']:.1e}, shape error rms "
                            f"{r['rms_shape_error']:.1e} max {r['max_shape_error']:.1e}")
    results["wall_s"] = time.perf_counter() - t_start
    return results


def _fmt_s(t: float | None) -> str:
    return "   never" if t is None else f"{t:7.3f}s"

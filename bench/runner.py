"""Run every case for every method, one after the other in one process.

Timing: only the method's own work is timed (``frame`` / ``relax`` calls: for the
paperpbd methods ``Simulator.step`` / ``Simulator.solve``); setting the frame's
targets and measuring strain happen outside the timed region.  Numba kernels are
warmed on small problems first.  Drag figures: p50 / p90 / max frame time over the
frames run, and the max edge strain after every frame (its worst, and how many
frames ended above 1e-3 or with a grabbed vertex off its target).  Relax figures:
the time at which each strain level is first reached; the paperpbd methods are asked
to ``solve`` to the next level, so theirs are the times a user's
``solve(tolerance)`` takes; the peers are checked after chunks of iterations
(growing by the method's factor), upper bounds.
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
from paperpbd import metrics

LEVELS = (1e-3, 1e-5)
#: a drag frame "stays paper" below this max strain (the issue's interactive target)
FRAME_STRAIN = 1e-3
#: ... and with every grabbed vertex within this fraction of the sheet's size of its
#: target: every method holds its grabs exactly (the Simulator's solvers, Jacobi's and
#: scipy's fixed rows, pypbd's zero masses), and a solver that let them slip -- PD's
#: Anderson mixing with its history kept over a frame's start mixed the grabbed rows
#: back toward the last frame's targets, and its frames took one step each to 1e-3 --
#: would read as fast frames of paper.  (No drag of the benchmark asks for a taut sheet:
#: the Simulator's held_targets are its targets in every frame of every case.)
GRAB_TOLERANCE = 1e-9

SETTINGS = {
    # sizes, drag budgets per method (how many of each method's list), caps in seconds
    # quick: the first third of the drag (40 of 120 frames, same per-frame motion)
    # tolerance_cap: solver seconds for a drag run to a tolerance (one slow frame, where
    # the flat strip first buckles, takes seconds at 100k; the quick run's 40 frames of
    # the 10k point drag to 1e-3 take 5-6 s, with a few whole-sheet Gauss-Newton frames
    # of 1-2 s where PD stalls: at 4 s it ran 24 of them and named no median)
    # peer_cases: the cases the peers (jacobi, scipy-lsq, pypbd) run; the paperpbd
    # methods run every case
    # tolerance_methods: the methods whose tolerance runs are run (None: all)
    # relax_cap: at least the relax targets' longest time (report.py: 1e-5 within 2 s),
    # so that a target row is decided by the run, not by where a chunk ended (at 0.75 s
    # the 10k square's row read "never; lowest 3.4e-5 in 0.84 s")
    "quick": {"sizes": ["1k", "10k"], "n_budgets": 2, "drag_cap": 0.75, "relax_cap": 2.0,
              "tolerance_cap": 8.0, "tolerance_methods": ["auto"],
              "drag_cases": ["drag", "point-drag", "point-drag-isometric"],
              "relax_cases": ["relax", "relax-irregular"],
              "peer_cases": ["drag", "relax"],
              "drag_frames": cases.DRAG_FRAMES, "quick_frames": 40, "shape_sizes": ["1k"],
              "shape_meshes": ["delaunay"], "shape_unshaped": False, "shape_cap": 0.75},
    "full": {"sizes": ["1k", "10k", "100k"], "n_budgets": 3, "drag_cap": 6.0,
             "tolerance_cap": 60.0, "relax_cap": 15.0,
             "drag_cases": list(cases.DRAG_CASES), "relax_cases": list(cases.RELAX_CASES),
             # the peers skip the irregular edge drag and relax (the point drag is on
             # the irregular strip): the full run stays near 20 minutes
             "peer_cases": ["drag", "point-drag", "relax"],
             "drag_frames": cases.DRAG_FRAMES, "shape_sizes": ["1k", "10k"],
             "shape_meshes": ["grid", "delaunay"], "shape_unshaped": True, "shape_cap": 5.0},
}
#: relax stops once max strain is below this
RELAX_STOP = 1e-6


def strain_of(problem: cases.Problem, x: np.ndarray) -> float:
    """Max edge strain of positions x (N, 3) (nan where x is not finite)."""
    x = np.asarray(x, dtype=np.float64)
    if not np.isfinite(x).all():
        return float("nan")
    return float(metrics.edge_strain(problem.sheet, x).max())


def grab_miss(problem: cases.Problem, x: np.ndarray, targets: np.ndarray) -> float:
    """The largest distance of a grabbed vertex from its target, over the sheet's size
    (nan where x is not finite)."""
    x = np.asarray(x, dtype=np.float64)
    return metrics.grab_residual(x, problem.grabbed, targets) / problem.sheet.size


def frame_stats(times: list[float], strains: list[float],
                misses: list[float] | None = None) -> dict:
    """p50 / p90 / max frame time (s) and the per-frame strain summary of a drag run;
    a frame is over where its strain is over FRAME_STRAIN or (``misses``: each frame's
    ``grab_miss``) a grab is off its target by more than GRAB_TOLERANCE."""
    t = np.asarray(times)
    finite = all(math.isfinite(s) for s in strains)
    misses = [0.0] * len(strains) if misses is None else misses
    return {"median_frame_s": float(np.median(t)), "p90_frame_s": float(np.percentile(t, 90)),
            "max_frame_s": float(t.max()),
            "max_strain": float(max(strains)) if finite else float("nan"),
            "median_strain": float(np.median(strains)) if finite else float("nan"),
            "final_strain": float(strains[-1]),
            "max_grab_miss": float(np.max(misses)),
            "frames_over": int(sum(not (s <= FRAME_STRAIN and m <= GRAB_TOLERANCE)
                                   for s, m in zip(strains, misses, strict=True)))}


def run_drag(method: Method, problem: cases.Problem, budget: int, cap: float,
             tolerance: float = 0.0, on_frame=None) -> dict:
    """Run the problem's frames, each ``budget`` iterations (stopping early below
    ``tolerance`` where > 0), until the frames end or ``cap`` seconds of frame time;
    ``on_frame(positions)`` after each frame, outside the timing."""
    method.prepare(problem, budget, tolerance)
    times, strains, misses = [], [], []
    for f in range(1, problem.frames + 1):
        targets = problem.targets(f)
        method.set_targets(targets)
        t0 = time.perf_counter()
        method.frame()
        times.append(time.perf_counter() - t0)
        strains.append(strain_of(problem, method.positions()))
        misses.append(grab_miss(problem, method.positions(), targets))
        if on_frame is not None:
            on_frame(method.positions())
        if not math.isfinite(strains[-1]) or sum(times) > cap:
            break
    label = f"{budget} @ {tolerance:g}" if tolerance > 0 else budget
    return {"case": problem.case, "method": method.name, "budget": label,
            "frames_run": len(times), "frames": problem.frames,
            **frame_stats(times, strains, misses),
            "final_max_dihedral_deg": max_dihedral_deg(problem, method.positions()),
            "frame_s": times, "frame_strain": strains}


def max_dihedral_deg(problem: cases.Problem, x: np.ndarray) -> float:
    """The largest angle between neighbouring faces (degrees): a fold or crumple where a
    sheet should bend smoothly (nan where x is not finite)."""
    x = np.asarray(x, dtype=np.float64)
    if not np.isfinite(x).all():
        return float("nan")
    return float(np.degrees(np.nanmax(metrics.dihedral_angles(problem.sheet, x))))


def _next_level(strain: float) -> float:
    """The next strain level a relax run asks for: 1e-3, then 1e-5, then RELAX_STOP."""
    return next((lv for lv in (*LEVELS, RELAX_STOP) if not strain < lv), RELAX_STOP)


def run_relax(method: Method, problem: cases.Problem, cap: float) -> dict:
    method.prepare(problem)
    t, iters = 0.0, 0
    chunk = float(method.relax_chunk)
    traj = [(0.0, 0, strain_of(problem, method.positions()))]
    last = 0.0
    # stop before a chunk that would run far past the cap (chunks grow geometrically)
    # (the first level in one call where the method asks for it, as a user's solve)
    one_call = method.relax_first_call > 0
    while t < cap and t + last * method.relax_growth <= 1.5 * cap:
        n = method.relax_first_call if one_call else max(1, int(round(chunk)))
        level = _next_level(traj[-1][2])
        t0 = time.perf_counter()
        done = method.relax(n, level)
        last = time.perf_counter() - t0
        t += last
        iters += n if done is None else done
        s = strain_of(problem, method.positions())
        traj.append((t, iters, s))
        if not math.isfinite(s) or s < RELAX_STOP:
            break
        if one_call:
            one_call, last = False, 0.0  # the chunks after it are not as long
        elif not s < level:  # the level was not reached in this chunk: a longer one
            chunk *= method.relax_growth
    finite = [p for p in traj if math.isfinite(p[2])]
    out = {"case": problem.case, "method": method.name, "trajectory": traj, "cap_s": cap,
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

    return {"newton_factorisation": "supernodal Cholesky (solvers/cholesky.py)",
            "lscpu": "\n".join(lscpu.splitlines()[:12]),
            "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__,
            "numba_threads": numba.get_num_threads(), "date": time.strftime("%Y-%m-%d %H:%M UTC",
                                                                             time.gmtime())}


def warm_up(methods: list[Method]) -> None:
    """Compile every numba kernel before anything is timed."""
    for m in methods:
        for build in cases.DRAG_CASES.values():
            p = build("warmup", cases.DRAG_FRAMES, 3)
            if p.isometric is None or isinstance(m, PaperpbdMethod):
                run_drag(m, p, m.budgets[0], cap=1.0)
        for build in cases.RELAX_CASES.values():
            run_relax(m, build("warmup"), cap=0.3)
    if any(isinstance(m, PaperpbdMethod) for m in methods):
        from bench.shape import run_shape

        for m in methods:
            if isinstance(m, PaperpbdMethod):
                run_shape("cone", "warmup", m.name, True, cap=0.5)


def _drag_runs(m: Method, cfg: dict) -> list[tuple[int, float]]:
    wanted = cfg.get("tolerance_methods")
    tol = list(m.tolerance_runs) if wanted is None or m.name in wanted else []
    return [(b, 0.0) for b in m.budgets[:cfg["n_budgets"]]] + tol


def run_bench(quick: bool = False, methods: list[str] | None = None,
              sizes: list[str] | None = None, cases_wanted: list[str] | None = None,
              relax_cap: float | None = None, log: Callable[[str], None] = print) -> dict:
    """Run the benchmark; ``cases_wanted`` names cases (drag, point-drag, drag-irregular,
    relax, relax-irregular, shape) or the families ``drag`` (every drag case of the
    settings) and ``relax``."""
    cfg = dict(SETTINGS["quick" if quick else "full"])
    if sizes:
        cfg["sizes"] = sizes
    if relax_cap is not None:
        cfg["relax_cap"] = relax_cap
    if cases_wanted:
        want = set(cases_wanted)
        cfg["drag_cases"] = [c for c in cases.DRAG_CASES if c in want or
                             ("drag" in want and c in cfg["drag_cases"])]
        cfg["relax_cases"] = [c for c in cases.RELAX_CASES if c in want or
                              ("relax" in want and c in cfg["relax_cases"])]
    run_shape_case = not cases_wanted or "shape" in cases_wanted
    ms, skipped = all_methods(methods)
    for line in skipped:
        log(line)
    results = {"settings": cfg, "machine": machine(), "skipped": skipped, "drag": [],
               "relax": [], "shape": [], "quick": quick}
    t_start = time.perf_counter()
    log("warming up the JIT ...")
    warm_up(ms)
    log(f"(warm-up took {time.perf_counter() - t_start:.0f} s)")
    # scipy's least_squares needs ~6 s a frame at 10k: the quick run keeps it to 1k
    if quick:
        for m in ms:
            if m.name == "scipy-lsq":
                m.sizes = ("1k",)

    def runs_case(m: Method, case: str, size: str) -> bool:
        if size not in m.sizes:
            skipped.append(f"{case} {size} {m.name}: not run at this size")
            return False
        if not isinstance(m, PaperpbdMethod) and case not in cfg["peer_cases"]:
            return False
        return True

    for size in cfg["sizes"]:
        for case in cfg["drag_cases"]:
            problem = cases.DRAG_CASES[case](size, cfg["drag_frames"], cfg.get("quick_frames"))
            for m in ms:
                if not runs_case(m, case, size):
                    continue
                slow = False
                for budget, tolerance in _drag_runs(m, cfg):
                    if slow and not tolerance:  # a smaller budget already exceeded the cap
                        skipped.append(f"{case} {size} {m.name} budget {budget}: not run (a "
                                       "smaller budget already exceeded the cap in one frame)")
                        continue
                    cap = cfg["tolerance_cap"] if tolerance else cfg["drag_cap"]
                    r = run_drag(m, problem, budget, cap, tolerance)
                    slow = r["median_frame_s"] > cfg["drag_cap"]
                    r.update(size=size, n_vertices=problem.n_vertices)
                    results["drag"].append(r)
                    log(f"{case:>14} {size:>4} {m.name:>9} {r['budget']!s:>10}: frame p50 "
                        f"{1e3 * r['median_frame_s']:8.2f} p90 {1e3 * r['p90_frame_s']:8.2f} "
                        f"max {1e3 * r['max_frame_s']:8.2f} ms, max strain "
                        f"{r['max_strain']:.2e}, {r['frames_over']} over 1e-3 "
                        f"({r['frames_run']}/{r['frames']} frames)")
        for case in cfg["relax_cases"]:
            problem = cases.RELAX_CASES[case](size)
            for m in ms:
                if not runs_case(m, case, size):
                    continue
                r = run_relax(m, problem, cfg["relax_cap"])
                r.update(size=size, n_vertices=problem.n_vertices)
                results["relax"].append(r)
                t3, t5 = r["time_to_0.001"], r["time_to_1e-05"]
                log(f"{case:>15} {size:>4} {m.name:>9}: to 1e-3 {_fmt_s(t3)}, to 1e-5 "
                    f"{_fmt_s(t5)}, best {r['best_strain']:.2e} in {r['total_s']:.2f} s")
        log(f"(size {size} done at {time.perf_counter() - t_start:.0f} s)")
    if run_shape_case:
        from bench.shape import SHAPES, run_shape

        solvers = [m.name for m in ms if isinstance(m, PaperpbdMethod)]
        for size in [s for s in cfg["shape_sizes"] if s in cfg["sizes"]]:
            for kind in SHAPES:
                for mesh in cfg["shape_meshes"]:
                    for name in solvers:
                        for shaped in (True, False) if cfg["shape_unshaped"] else (True,):
                            r = run_shape(kind, size, name, shaped, cfg["shape_cap"], mesh)
                            results["shape"].append(r)
                            log(f"shape {size:>4} {kind:>8} {mesh:>8} {name:>9} "
                                f"{'shaped' if shaped else 'unshaped':>8}: {r['time_s']:.3f} s"
                                f" ({r['iterations']} it), max strain {r['max_strain']:.1e}, "
                                f"shape error rms {r['rms_shape_error']:.1e} max "
                                f"{r['max_shape_error']:.1e}")
    results["wall_s"] = time.perf_counter() - t_start
    return results


def _fmt_s(t: float | None) -> str:
    return "   never" if t is None else f"{t:7.3f}s"

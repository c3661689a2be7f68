"""Solves on sheets larger than a frame's Gauss-Newton: does `solve(1e-6)` converge?

A jittered Delaunay strip 1 x 0.25 (bench.cases.jittered_rectangle, seed 1) held by one
vertex at the middle of each short end, Simulator defaults (`auto`).  Two starts:
``drag`` carries one end to (0.6, 0.125, 0.3) over 30 frames (the frames' budget, PD's
at these sizes), ``jump`` sets its target to (0.9, 0.125, 0.1) at once; then
`solve(1e-6)` (its 10,000-iteration default).  Reports the solve's iterations, its
Gauss-Newton steps, time and final max strain, and the process's peak memory.

    python bench/large_solve.py [--sizes 20k,30k] [--starts drag,jump]

Each size and start runs in a process of its own (peak memory is per process).  A 50k
drag takes about 100 s before its solve; the 100k jump (``--sizes 100k --starts jump``)
about 4 minutes and 2 GB.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench.cases import jittered_rectangle  # noqa: E402

#: size label -> grid cells (nx, ny) of the 1 x 0.25 strip
GRIDS = {"10k": (200, 50), "20k": (284, 71), "30k": (346, 87), "50k": (448, 112),
         "100k": (632, 158)}
STARTS = {"drag": ([0.6, 0.125, 0.3], 30), "jump": ([0.9, 0.125, 0.1], 0)}


def run(size: str, start: str) -> dict:
    from paperpbd.sheet import SheetModel
    from paperpbd.simulator import Simulator

    sheet = SheetModel(jittered_rectangle(1.0, 0.25, *GRIDS[size], seed=1))
    sim = Simulator(sheet)
    a = sheet.pattern.nearest_vertex([0.0, 0.125])[0]
    b = sheet.pattern.nearest_vertex([1.0, 0.125])[0]
    sim.grab([a, b])
    to, frames = STARTS[start]
    t0 = time.perf_counter()
    if frames:
        sim.drag(b, np.array(to), frames)
    else:
        sim.set_target(b, np.array(to))
    t1 = time.perf_counter()
    gn0 = getattr(sim.solver, "gn_steps", 0)  # hybrid's count (a newton solver has none)
    n = sim.solve(1e-6)
    t2 = time.perf_counter()
    gn = getattr(sim.solver, "gn_steps", 0) - gn0
    return {"size": size, "start": start, "n_vertices": sheet.n_vertices,
            "start_s": t1 - t0, "iterations": n, "gn_steps": gn, "solve_s": t2 - t1,
            "max_strain": sim.max_strain(), "method": sim.method,
            "peak_mb": peak_mb()}


def peak_mb() -> float:
    """This process's peak resident memory in MB: Linux's VmHWM, which is this
    program's own.  (ru_maxrss also counts the parent's resident memory at the fork
    before the exec: run after the quick benchmark in one ``bench/docs.py`` call, every
    row read the parent's 946 MB.)  ru_maxrss where there is no /proc."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def table(rows: list[dict]) -> str:
    out = ["| sheet | start | solve: iterations (Gauss-Newton) | time | max strain | "
           "peak memory |", "|---|---|---|---|---|---|"]
    for r in rows:
        start = f"{r['start']} ({r['start_s']:.0f} s)" if r["start"] == "drag" else r["start"]
        out.append(f"| {r['size']} ({r['n_vertices']}) | {start} | {r['iterations']} "
                   f"({r['gn_steps']}) | {r['solve_s']:.1f} s | {r['max_strain']:.1e} | "
                   f"{r['peak_mb']:.0f} MB |")
    return "\n".join(out)


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="20k,30k")
    ap.add_argument("--starts", default="drag,jump")
    ap.add_argument("--one", nargs=2, metavar=("SIZE", "START"), help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.one:
        print(json.dumps(run(*a.one)))
        return ""
    rows = []
    for size in a.sizes.split(","):
        for start in a.starts.split(","):
            done = subprocess.run([sys.executable, __file__, "--one", size, start],
                                  capture_output=True, text=True, check=True)
            rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
    text = table(rows)
    print(text)
    return text


if __name__ == "__main__":
    main()

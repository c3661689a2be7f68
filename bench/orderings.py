"""Fill-reducing orders of Gauss-Newton's matrix: minimum degree (SuperLU's) against
nested dissection (METIS, pymetis), which solvers/cholesky.py takes from
DISSECTION_FROM nodes on.  For each sheet: the node graph newton factors (its edges
and bend links, two point grabs), the operations of each order's factorisation (sum of
the squared column counts of L) and the nonzeros of L, and the order kept.

    python bench/orderings.py [--cases strip1k,strip10k,cone10k,...]

Counts, not times: the same on every machine."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: strip label -> grid cells (nx, ny) of the jittered 1 x 0.25 strip (seed 1)
STRIPS = {"1k": (64, 16), "2k": (90, 22), "4k": (126, 32), "6k": (155, 39),
          "10k": (200, 50), "20k": (284, 71), "30k": (346, 87), "50k": (448, 112)}
DEFAULT = ",".join([f"strip{k}" for k in STRIPS] + ["cone1k", "cone10k", "square1k",
                                                     "square10k"])


def node_graph(case: str):
    """(keys, nodes, vertices): the sorted node pairs I * nodes + J of newton's matrix."""
    from bench import cases, shape
    from paperpbd.sheet import SheetModel
    from paperpbd.simulator import Simulator

    if case.startswith("strip"):
        sheet = SheetModel(cases.jittered_rectangle(1.0, 0.25, *STRIPS[case[5:]], seed=1))
        grabbed = [sheet.pattern.nearest_vertex(p)[0] for p in ([0.0, 0.125], [1.0, 0.125])]
    elif case.startswith("cone"):
        sheet, a, b, _ = shape.cone_problem(case[4:], "delaunay")
        grabbed = [a, b]
    else:
        p = cases.relax(case[6:], irregular=True)
        sheet, grabbed = p.sheet, p.grabbed
    sim = Simulator(sheet, method="newton")
    sim.grab(grabbed)
    gn = sim.solver
    gn.refresh(sim.control)
    return gn._build_pattern(False).node_keys, gn.n_dof // 3, sheet.n_vertices


def row(case: str) -> str:
    from paperpbd.solvers import cholesky as ch

    keys, n, nv = node_graph(case)
    ptr, idx = ch._csr(keys // n, keys % n, n)
    mmd = ch._min_degree_order(ptr, idx, n)
    nd = ch.dissection_order(ptr, idx, n)
    ops = [ch.order_operations(o, keys, n) for o in (mmd, nd)]
    kept = ch._fill_order(ptr, idx, n)
    name = "dissection" if np.array_equal(kept, nd) and not np.array_equal(kept, mmd) \
        else "minimum degree"
    return (f"| {case} | {nv} | {ops[0]:.3g} | {ops[1]:.3g} | {ops[1] / ops[0] - 1:+.0%} "
            f"| {name} |")


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=DEFAULT)
    a = ap.parse_args(argv)
    lines = ["| sheet | vertices | operations, minimum degree | nested dissection | "
             "change | kept |", "|---|---|---|---|---|---|"]
    for case in a.cases.split(","):
        lines.append(row(case))
        print(lines[-1], flush=True)
    return "\n".join(lines)


if __name__ == "__main__":
    main()

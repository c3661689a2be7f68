"""Benchmark report: markdown tables, JSON, speed-against-error PNG plots."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from bench.shape import TARGET_S as SHAPE_TARGETS
from paperpbd.pattern.io import atomic_write

#: the issue's targets: drag median frame time per size (s) at max strain 1e-3
DRAG_TARGET_S = {"10k": 0.010, "100k": 0.100}
TARGET_STRAIN = 1e-3


def duration(t: float | None) -> str:
    """Seconds as "12.3 ms" under one second, "1.23 s" from it (— for None)."""
    return "—" if t is None else (f"{1e3 * t:.1f} ms" if t < 1 else f"{t:.2f} s")


def _e(v: float | None) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:.1e}"


def drag_table(results: dict, case: str = "drag") -> str:
    """One row per method and budget, one cell per size: p50 / p90 / max frame time,
    the worst frame's max strain and the frames that ended over 1e-3."""
    sizes = results["settings"]["sizes"]
    rows = {}
    for r in results["drag"]:
        if r.get("case", "drag") == case:
            rows.setdefault((r["method"], r["budget"]), {})[r["size"]] = r
    if not rows:
        return "(not run)"
    head = "| method | iterations / frame | " + " | ".join(
        f"{s}: frame p50 / p90 / max; worst max strain, frames over 1e-3 (frames run); "
        "final max dihedral" for s in sizes) + " |"
    lines = [head, "|" + "---|" * (2 + len(sizes))]
    for (m, b), by in rows.items():
        cells = []
        for s in sizes:
            r = by.get(s)
            if r is None:
                cells.append("—")
                continue
            times = (f"{duration(r['median_frame_s'])} / {duration(r.get('p90_frame_s'))} / "
                     f"{duration(r.get('max_frame_s'))}")
            fold = r.get("final_max_dihedral_deg")
            cells.append(f"{times}; {_e(r['max_strain'])}, {r.get('frames_over', '?')} "
                         f"({r['frames_run']}/{r['frames']})"
                         + ("" if fold is None else f"; {fold:.0f} deg"))
        lines.append(f"| {m} | {b} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def relax_table(results: dict, case: str = "relax") -> str:
    sizes = results["settings"]["sizes"]
    rows = {}
    for r in results["relax"]:
        if r.get("case", "relax") == case:
            rows.setdefault(r["method"], {})[r["size"]] = r
    if not rows:
        return "(not run)"
    head = "| method | " + " | ".join(f"{s}: to 1e-3, to 1e-5, lowest (time run)"
                                     for s in sizes) + " |"
    lines = [head, "|" + "---|" * (1 + len(sizes))]
    for m, by in rows.items():
        cells = []
        for s in sizes:
            r = by.get(s)
            cells.append("—" if r is None else
                         f"{duration(r['time_to_0.001'])}, {duration(r['time_to_1e-05'])}, "
                         f"{_e(r['best_strain'])} ({duration(r['total_s'])})")
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def shape_table(results: dict) -> str:
    rows = results.get("shape", [])
    if not rows:
        return "(not run)"
    lines = ["| shape | mesh | size (vertices) | method | initial shape | time to 1e-6 | "
             "max strain | shape error rms | shape error max | iterations |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        t = duration(r["time_s"])
        t = t if r.get("converged", True) else f"not reached in {t}"
        lines.append(f"| {r['shape']} | {r.get('mesh', 'grid')} | {r['size']} "
                     f"({r['n_vertices']}) | {r['method']} | "
                     f"{'developable' if r['shaped'] else 'none (B onto A)'} | "
                     f"{t} | {_e(r['max_strain'])} | "
                     f"{_e(r['rms_shape_error'])} | {_e(r['max_shape_error'])} | "
                     f"{r['iterations']} |")
    return "\n".join(lines)


def _time_to(traj: list, level: float) -> float | None:
    for t, _n, s in traj:
        if math.isfinite(s) and s <= level:
            return t
    return None


def relax_ratios(results: dict, ours: str) -> list[dict]:
    """Speed of ``ours`` against each peer at equal max strain, relax case.

    The level is 1e-3, or the lowest strain the peer reached when it never got to
    1e-3 (then the peer's time is its time to that lowest strain, and the ratio is
    a lower bound: the peer was stopped at its cap)."""
    by = {(r["method"], r["size"]): r for r in results["relax"]
          if r.get("case", "relax") == "relax"}
    out = []
    for (m, size), peer in by.items():
        mine = by.get((ours, size))
        if m == ours or mine is None:
            continue
        level = max(TARGET_STRAIN, peer["best_strain"])
        tp, to = _time_to(peer["trajectory"], level), _time_to(mine["trajectory"], level)
        out.append({"size": size, "peer": m, "level": level, "peer_s": tp, "ours_s": to,
                    "ratio": (tp / to) if tp and to else None,
                    "lower_bound": peer["best_strain"] > TARGET_STRAIN})
    return out


def drag_ratios(results: dict, ours: str) -> list[dict]:
    """Drag: for each peer point, our fastest point with worst max strain at least as
    low; ratio = peer median frame / ours."""
    out = []
    for p in results["drag"]:
        if p["method"] == ours or not math.isfinite(p["max_strain"]):
            continue
        mine = [r for r in results["drag"] if r["method"] == ours and r["size"] == p["size"]
                and r.get("case") == p.get("case")
                and math.isfinite(r["max_strain"]) and r["max_strain"] <= p["max_strain"]]
        best = min(mine, key=lambda r: r["median_frame_s"]) if mine else None
        out.append({"case": p.get("case", "drag"), "size": p["size"], "peer": p["method"],
                    "peer_budget": p["budget"],
                    "peer_strain": p["max_strain"], "peer_s": p["median_frame_s"],
                    "ours_budget": best["budget"] if best else None,
                    "ours_s": best["median_frame_s"] if best else None,
                    "ratio": p["median_frame_s"] / best["median_frame_s"] if best else None})
    return out


def plot(results: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    methods = sorted({r["method"] for r in results["drag"] + results["relax"]})
    colour = {m: f"C{k}" for k, m in enumerate(methods)}
    drag_cases = sorted({r.get("case", "drag") for r in results["drag"]})
    relax_cases = sorted({r.get("case", "relax") for r in results["relax"]})
    for size, case in [(s, c) for s in results["settings"]["sizes"] for c in drag_cases]:
        rows = [r for r in results["drag"] if r["size"] == size and r.get("case", "drag") == case]
        if rows:
            fig, ax = plt.subplots(figsize=(6, 4.5))
            for m in methods:
                pts = sorted((r["median_frame_s"], r["max_strain"], r["budget"])
                             for r in rows if r["method"] == m and math.isfinite(r["max_strain"]))
                if pts:
                    ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", color=colour[m],
                              label=m)
                    for t, s, b in pts:
                        ax.annotate(str(b), (t, s), fontsize=7, xytext=(3, 3),
                                    textcoords="offset points")
            ax.axhline(TARGET_STRAIN, color="k", ls=":", lw=1)
            if size in DRAG_TARGET_S:
                ax.axvline(DRAG_TARGET_S[size], color="k", ls="--", lw=1)
            ax.set(xlabel="median frame time [s]", ylabel="worst-frame max edge strain",
                   title=f"{case}, {size} vertices ({rows[0]['n_vertices']}); labels: iterations")
            ax.legend(fontsize=8)
            fig.tight_layout()
            p = out / f"{case}_{size}.png"
            fig.savefig(p, dpi=90)
            plt.close(fig)
            paths.append(p)
    for size, case in [(s, c) for s in results["settings"]["sizes"] for c in relax_cases]:
        rows = [r for r in results["relax"] if r["size"] == size and r.get("case", "relax") == case]
        if rows:
            fig, ax = plt.subplots(figsize=(6, 4.5))
            for r in rows:
                traj = [(t, s) for t, _n, s in r["trajectory"] if t > 0 and math.isfinite(s)]
                if traj:
                    ax.loglog(*zip(*traj, strict=True), ".-", color=colour[r["method"]],
                              label=r["method"], ms=3)
            for level in (1e-3, 1e-5):
                ax.axhline(level, color="k", ls=":", lw=1)
            if size == "10k":
                ax.axvline(0.5, color="k", ls="--", lw=1)
                ax.axvline(2.0, color="k", ls="--", lw=1)
            ax.set(xlabel="wall time [s]", ylabel="max edge strain",
                   title=f"{case}, {size} vertices ({rows[0]['n_vertices']})")
            ax.legend(fontsize=8)
            fig.tight_layout()
            p = out / f"{case}_{size}.png"
            fig.savefig(p, dpi=90)
            plt.close(fig)
            paths.append(p)
    # cost growth: relax time to 1e-3 against N, with an N^1.2 reference
    fig, ax = plt.subplots(figsize=(6, 4.5))
    any_line = False
    for m in methods:
        pts = sorted((r["n_vertices"], r["time_to_0.001"]) for r in results["relax"]
                     if r["method"] == m and r["time_to_0.001"]
                     and r.get("case", "relax") == "relax")
        if len(pts) >= 1:
            ax.loglog(*zip(*pts, strict=True), "o-", color=colour[m], label=m)
            if len(pts) >= 2 and not any_line:
                n0, t0 = pts[0]
                ns = np.array([n0, 100 * n0])
                ax.loglog(ns, t0 * (ns / n0) ** 1.2, "k--", lw=1, label="N^1.2 from " + m)
                any_line = True
    ax.set(xlabel="vertices N", ylabel="relax: time to max strain 1e-3 [s]",
           title="cost growth")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    p = out / "growth.png"
    fig.savefig(p, dpi=90)
    plt.close(fig)
    paths.append(p)
    return paths


DRAG_CASE_NAMES = ("drag", "drag-irregular", "point-drag", "point-drag-isometric")
#: case -> what it is, the section titles of the report
CASE_TITLES = {
    "drag": "regular strip, whole end edges held and carried",
    "drag-irregular": "jittered Delaunay strip, whole end edges held and carried",
    "point-drag": "jittered Delaunay strip, one vertex held at each short end, one carried",
    "point-drag-isometric": "the point drag of a 10 cm strip of 80 g/m2 paper bent by the "
                            "isometric energy instead of the bend links",
    "relax": "regular square compressed by 20%, pinned edges",
    "relax-irregular": "jittered Delaunay square compressed by 20%, pinned edges",
}
#: the issue's point-grab drag target: median frame per size (s), every frame < 1e-3
POINT_DRAG_TARGET_S = {"10k": 0.010, "100k": 0.100}
#: the issue's shaped solve to 1e-6: (shape, mesh, size) -> seconds (bench/shape.py's
#: TARGET_S; the 100k cone's is shown by ``python bench/shape.py``, not in this report)
SHAPE_TARGET_S = {("cone", "delaunay", "1k"): SHAPE_TARGETS["1k"],
                  ("cone", "delaunay", "10k"): SHAPE_TARGETS["10k"],
                  ("cylinder", "delaunay", "10k"): SHAPE_TARGETS["10k"]}


def _drag_target(results: dict, ours: str, case: str, size: str, limit: float) -> str | None:
    runs = [r for r in results["drag"] if r["method"] == ours and r["size"] == size
            and r.get("case", "drag") == case]
    pts = [r for r in runs if math.isfinite(r["max_strain"]) and r["frames_run"] == r["frames"]]
    if not runs:
        return None
    if not pts:
        best = min(runs, key=lambda r: r["median_frame_s"])
        return (f"| {case} {size}: median frame < {duration(limit)}, max strain < 1e-3 every "
                f"frame | no run finished its frames within the cap (fastest: "
                f"{duration(best['median_frame_s'])} median, {best['frames_run']}/{best['frames']}"
                f" frames, worst {_e(best['max_strain'])}) | missed |")
    ok = [r for r in pts if r["max_strain"] <= TARGET_STRAIN]
    if ok:
        best = min(ok, key=lambda r: r["median_frame_s"])
        text = (f"{duration(best['median_frame_s'])} median frame at worst {_e(best['max_strain'])}"
                f" ({best['budget']} it)")
        met = best["median_frame_s"] < limit
    else:
        best = min(pts, key=lambda r: r["max_strain"])
        text = (f"never under 1e-3 every frame; lowest worst {_e(best['max_strain'])} at "
                f"{duration(best['median_frame_s'])} ({best['budget']} it, "
                f"{best.get('frames_over', '?')} frames over)")
        met = False
    return (f"| {case} {size}: median frame < {duration(limit)}, max strain < 1e-3 every "
            f"frame | {text} | {'met' if met else 'missed'} |")


def targets(results: dict, ours: str = "auto") -> list[str]:
    """The issue's targets, each met or missed with the measured figure (markdown rows)."""
    rows = ["| target | measured | |", "|---|---|---|"]
    for case, table in (("drag", DRAG_TARGET_S), ("point-drag", POINT_DRAG_TARGET_S),
                        ("point-drag-isometric", POINT_DRAG_TARGET_S)):
        for size, limit in table.items():
            row = _drag_target(results, ours, case, size, limit)
            if row:
                rows.append(row)
    for r in results["relax"]:
        if r["method"] != ours or r["size"] != "10k":
            continue
        case = r.get("case", "relax")
        # no 1e-5 row for the jittered square: its triangles have no straight lines of
        # edges to bend along, and its strain crawls at about 5e-5 (newton from the
        # start: 5.75e-5 after 80 steps, 5.40e-5 after 2120, 114 s at 10k; 5.65e-5 after
        # 2520 at 1k; tests/test_converge.py)
        levels = ((1e-3, 0.5),) if case == "relax-irregular" else ((1e-3, 0.5), (1e-5, 2.0))
        for level, limit in levels:
            t = r[f"time_to_{level:g}"]
            text = duration(t) if t is not None else (f"never; lowest {_e(r['best_strain'])} in "
                                                  f"{duration(r['total_s'])}")
            rows.append(f"| {case} 10k: max strain < {level:g} within {limit:g} s | {text} | "
                        f"{'met' if t is not None and t < limit else 'missed'} |")
    for r in results.get("shape", []):
        limit = SHAPE_TARGET_S.get((r["shape"], r.get("mesh"), r["size"]))
        if r["method"] != ours or not r["shaped"] or limit is None:
            continue
        done = r.get("converged", False)
        text = (duration(r["time_s"]) if done else
                f"not reached: {_e(r['max_strain'])} after {duration(r['time_s'])}")
        rows.append(f"| shaped {r['shape']} ({r['mesh']}, {r['n_vertices']} vertices): solve "
                    f"to 1e-6 within {duration(limit)} | {text} | "
                    f"{'met' if done and r['time_s'] < limit else 'missed'} |")
    times = sorted((r["n_vertices"], r["time_to_0.001"]) for r in results["relax"]
                   if r["method"] == ours and r["time_to_0.001"]
                   and r.get("case", "relax") == "relax")
    for (n0, t0), (n1, t1) in zip(times, times[1:], strict=False):
        k = math.log(t1 / t0) / math.log(n1 / n0)
        rows.append(f"| growth <= N^1.2 (relax, time to 1e-3), {n0} -> {n1} vertices | "
                    f"N^{k:.2f} | {'met' if k <= 1.2 else 'missed'} |")
    return rows


def markdown(results: dict, ours: str = "auto") -> str:
    cfg, mach = results["settings"], results["machine"]
    parts = [f"# paperpbd benchmark ({'quick' if results['quick'] else 'full'} run)", "",
             f"{mach['date']}, Python {mach['python']}, numpy {mach['numpy']}, scipy "
             f"{mach['scipy']}, numba {mach['numba']} ({mach['numba_threads']} threads), newton "
             f"factorisation {mach.get('newton_factorisation', '?')}; "
             f"run took {results['wall_s']:.0f} s.", "", "```", mach["lscpu"], "```", "",
             f"Caps: a drag run stops after {cfg['drag_cap']} s of solver time "
             f"({cfg.get('tolerance_cap', cfg['drag_cap'])} s for a run to a tolerance; frames run "
             f"are shown); a relax run after {cfg['relax_cap']} s.", ""]
    for line in results["skipped"]:
        parts.append(f"- {line}")
    parts += ["", f"## targets ({ours})", "", *targets(results, ours)]
    for case, what in CASE_TITLES.items():
        table = (drag_table(results, case) if case in DRAG_CASE_NAMES
                 else relax_table(results, case))
        if table != "(not run)":
            parts += ["", f"## {case}: {what}", "", table]
    parts += ["", "## shape (closed cylinder, closed cone; shape error relative to the sheet "
              "size, after the best rigid motion)", "", shape_table(results),
              "", f"## {ours} against the peers at equal max strain", "",
              "| case | size | peer | level | peer | ours | ratio |",
              "|---|---|---|---|---|---|---|"]
    for q in relax_ratios(results, ours):
        if q["peer_s"] == 0.0:
            ratio = "— (peer never went below its start)"
        elif q["ratio"] is None:
            ratio = "— (ours never as low)"
        else:
            ratio = f"{'>' if q['lower_bound'] else ''}{q['ratio']:.0f}x"
        parts.append(f"| relax | {q['size']} | {q['peer']} | {q['level']:.1e} | "
                     f"{duration(q['peer_s'])} | {duration(q['ours_s'])} | {ratio} |")
    for q in drag_ratios(results, ours):
        ratio = "— (ours never as low)" if q["ratio"] is None else f"{q['ratio']:.1f}x"
        parts.append(f"| {q['case']} | {q['size']} | {q['peer']} ({q['peer_budget']} it) | "
                     f"{q['peer_strain']:.1e} | {duration(q['peer_s'])} | {duration(q['ours_s'])} "
                     f"({q['ours_budget']} it) | {ratio} |")
    return "\n".join(parts) + "\n"


#: relax trajectories in results.json keep at most this many (log-spaced) points: a PD
#: method checked every step writes thousands in its cap (5 MB of JSON a full run)
JSON_TRAJECTORY_POINTS = 300


def compact(results: dict) -> dict:
    """A copy for results.json: relax trajectories thinned to JSON_TRAJECTORY_POINTS
    log-spaced points (first and last kept; the times to each level are fields of
    their own), floats to 6 significant digits."""
    def thin(traj: list) -> list:
        if len(traj) <= JSON_TRAJECTORY_POINTS:
            return traj
        keep = np.unique(np.r_[0, np.geomspace(1, len(traj) - 1, JSON_TRAJECTORY_POINTS - 1)
                               .astype(int)])
        return [traj[k] for k in keep]

    def rounded(v):
        if isinstance(v, float):
            return float(f"{v:.6g}")
        if isinstance(v, dict):
            return {k: rounded(w) for k, w in v.items()}
        if isinstance(v, (list, tuple)):
            return [rounded(w) for w in v]
        return v

    out = dict(results)
    out["relax"] = [dict(r, trajectory=thin(r["trajectory"])) for r in results["relax"]]
    return rounded(out)


def write(results: dict, out: Path, ours: str = "auto") -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    paths = plot(results, out)
    md = markdown(results, ours)

    def dump(path: Path, text: str) -> None:
        atomic_write(path, lambda tmp: Path(tmp).write_text(text))

    dump(out / "results.md", md)
    dump(out / "results.json", json.dumps(compact(results), indent=1, default=float))
    return [out / "results.md", out / "results.json", *paths]

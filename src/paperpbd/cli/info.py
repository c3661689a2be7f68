"""Describe a pattern file: size, pieces, holes, slits, creases by type, seams, units, and
problems (slivers, tiny edges; for drawings also open outlines, overlapping pieces and
fold lines that end inside the paper, each naming its SVG element or FOLD edge).

Coordinates are the pattern's own (drawing) coordinates, the ones a scene's ``near``
points use: for an SVG, x as in the file and y measured up (y = top + bottom - y_svg of
the page box), in mm when the document's size is in physical units, else user units.
``--json`` prints one JSON object with the keys pieces, holes, slits, creases (mountain,
valley, unassigned, facet), seams, units, size, vertices, triangles, problems, and more."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from paperpbd.pattern import load_pattern
from paperpbd.pattern.validate import cross2
from paperpbd.sheet import SheetModel

SLIVER_ASPECT = 100.0
TINY_EDGE = 1e-6


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("pattern", type=Path, help="pattern file (mesh, .svg drawing, .fold)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--spacing", type=float,
                   help="drawings: mesh spacing in drawing units (default: diagonal / 40)")
    p.add_argument("--convention", choices=("auto", "origami", "net"), default="auto",
                   help="SVG line convention (default: chosen from the drawing)")
    p.add_argument("--tabs", choices=("keep", "cut"), default="keep",
                   help="SVG nets: cut off glue tabs (their folds become the seam edges)")


def problems(sheet: SheetModel) -> list[str]:
    """Warnings about a valid pattern that may simulate badly."""
    out = []
    t = sheet.triangles
    r = sheet.rest
    a, b, c = r[t[:, 0]], r[t[:, 1]], r[t[:, 2]]
    area = 0.5 * np.abs(cross2(b - a, c - a))
    longest = np.maximum.reduce([np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1),
                                 np.linalg.norm(a - c, axis=1)])
    aspect = longest ** 2 / (2 * area)  # longest edge over the height onto it
    bad = np.flatnonzero(aspect > SLIVER_ASPECT)
    if bad.size:
        out.append(f"{bad.size} sliver triangle(s) with aspect ratio over {SLIVER_ASPECT:g} "
                   f"(worst: triangle {bad[np.argmax(aspect[bad])]}, {aspect.max():.3g})")
    tiny = np.flatnonzero(sheet.edge_rest_length < TINY_EDGE * sheet.size)
    if tiny.size:
        e = sheet.edges[tiny[0]]
        out.append(f"{tiny.size} edge(s) shorter than {TINY_EDGE:g} of the sheet size "
                   f"(first: edge {e[0]}-{e[1]})")
    return out


def _crease_lines(pattern) -> dict[str, int]:
    cr = pattern.creases
    kinds = {}
    for li, a in zip(cr.line.tolist(), cr.assignment.tolist(), strict=True):
        kinds.setdefault(li, a)
    v = list(kinds.values())
    return {"mountain": v.count("M"), "valley": v.count("V"),
            "unassigned": v.count("U") + v.count("F"), "facet": 0, "free": v.count("F")}


def describe(path: Path, spacing: float | None = None, convention: str = "auto",
             tabs: str = "keep") -> dict:
    """Everything ``info`` prints, as a dict (see the module docstring)."""
    t0 = time.perf_counter()
    ext = path.suffix.lower()
    extra: dict = {}
    if ext == ".svg":
        from paperpbd.pattern.svg import layout_svg

        layout, drawing = layout_svg(path, spacing=spacing, convention=convention,
                                     strict=False, tabs=tabs)
        pattern = layout.pattern
        found = list(layout.problems)
        counts = {"pieces": layout.pieces, "holes": layout.holes,
                  "slits": len(layout.slit_lines), "creases": layout.crease_counts()}
        extra = {"convention": drawing.convention, "page": list(drawing.page),
                 "svg_y": f"y_svg = {drawing.flip:.9g} - y"}
    elif ext == ".fold":
        from paperpbd.pattern.fold import layout_fold

        pattern, summ = layout_fold(path, spacing=spacing, strict=False)
        asg = summ["assignments"]
        found = list(summ["problems"])
        counts = {"pieces": summ["pieces"], "holes": None, "slits": asg["C"],
                  "creases": {"mountain": asg["M"], "valley": asg["V"],
                              "unassigned": asg["U"], "facet": asg["F"] + asg["J"]}}
    else:
        pattern = load_pattern(path)
        found = []
        counts = {"pieces": None, "holes": None, "slits": 0,
                  "creases": _crease_lines(pattern)}
    seconds = time.perf_counter() - t0
    sheet = SheetModel(pattern)
    loops = len(sheet.boundary_loops)
    if counts["pieces"] is None:
        counts["pieces"] = sheet.n_pieces
    if counts["holes"] is None:
        # every piece has one outer loop; the other loops are holes (or slits)
        counts["holes"] = max(loops - sheet.n_pieces - counts["slits"], 0)
    lo, hi = pattern.rest.min(0), pattern.rest.max(0)
    found += problems(sheet)
    return {
        "file": str(path), **counts, "seams": len(pattern.seams),
        "seam_labels": [s.label for s in pattern.seams],
        "units": pattern.units, "size": [float(hi[0] - lo[0]), float(hi[1] - lo[1])],
        "extent": [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])],
        "area": pattern.area(), "vertices": pattern.n_vertices,
        "triangles": pattern.n_triangles, "edges": sheet.n_edges,
        "bend_edges": len(sheet.bend_edges), "boundary_loops": loops,
        "boundary_loop_sizes": [len(loop) for loop in sheet.boundary_loops],
        "crease_edges": len(pattern.creases), "texture": str(pattern.texture or ""),
        "edge_length": [float(sheet.edge_rest_length.min()),
                        float(sheet.edge_rest_length.max())],
        "piece_list": _pieces(pattern, sheet),
        "read_seconds": seconds, **extra, "problems": found,
    }


def _pieces(pattern, sheet) -> list[dict]:
    """The numbers a scene's "pieces" section uses: each piece's vertex count, extent
    and first vertex."""
    out = []
    for k in range(sheet.n_pieces):
        v = np.flatnonzero(sheet.piece == k)
        lo, hi = pattern.rest[v].min(0), pattern.rest[v].max(0)
        out.append({"piece": k, "vertices": int(v.size), "first_vertex": int(v[0]),
                    "extent": [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])]})
    return out


def run(args: argparse.Namespace) -> int:
    d = describe(args.pattern, args.spacing, args.convention, args.tabs)
    if args.json:
        print(json.dumps(d))
        return 0
    u = f" {d['units']}" if d["units"] else ""
    lo0, lo1, hi0, hi1 = d["extent"]
    c = d["creases"]
    print(f"{args.pattern}")
    print(f"  vertices: {d['vertices']}, triangles: {d['triangles']}, "
          f"edges: {d['edges']}, bend edges: {d['bend_edges']}")
    print(f"  extent: [{lo0:.4g}, {hi0:.4g}] x [{lo1:.4g}, {hi1:.4g}]{u}, "
          f"area {d['area']:.4g}; size {d['size'][0]:.4g} x {d['size'][1]:.4g}{u}")
    print(f"  units: {d['units'] or 'none given'}"
          + (f"; SVG coordinates: x as drawn, {d['svg_y']}" if "svg_y" in d else ""))
    print(f"  pieces: {d['pieces']}; boundary loops: {d['boundary_loops']} "
          f"({', '.join(str(n) for n in d['boundary_loop_sizes'])} vertices)")
    for q in d["piece_list"]:
        e = q["extent"]
        print(f"    piece {q['piece']}: {q['vertices']} vertices, [{e[0]:.4g}, {e[2]:.4g}] x "
              f"[{e[1]:.4g}, {e[3]:.4g}], first vertex {q['first_vertex']}")
    print(f"  holes: {d['holes']}, slits: {d['slits']}, seams: {d['seams']}"
          + (f" ({', '.join(d['seam_labels'])})" if d["seam_labels"] else ""))
    print(f"  crease lines: {c['mountain']} mountain, {c['valley']} valley, "
          f"{c['unassigned']} unassigned, {c['facet']} facet; {d['crease_edges']} crease "
          "edges" + (f"; convention: {d['convention']}" if "convention" in d else ""))
    print(f"  texture: {d['texture'] or 'none'}; "
          f"edge length: {d['edge_length'][0]:.3g} .. {d['edge_length'][1]:.3g}")
    print("  problems: " + ("none" if not d["problems"] else ""))
    for line in d["problems"]:
        print(f"    - {line}")
    return 0

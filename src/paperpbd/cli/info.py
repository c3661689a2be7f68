"""Describe a pattern file: size, pieces, boundary loops, and problems (slivers, tiny edges)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from paperpbd.pattern import load_pattern
from paperpbd.pattern.validate import cross2
from paperpbd.sheet import SheetModel

SLIVER_ASPECT = 100.0
TINY_EDGE = 1e-6


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("pattern", type=Path, help="pattern mesh file")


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


def run(args: argparse.Namespace) -> int:
    pattern = load_pattern(args.pattern)
    sheet = SheetModel(pattern)
    lo, hi = pattern.rest.min(0), pattern.rest.max(0)
    print(f"{args.pattern}")
    print(f"  vertices: {pattern.n_vertices}, triangles: {pattern.n_triangles}, "
          f"edges: {sheet.n_edges}, bend edges: {len(sheet.bend_edges)}")
    print(f"  extent: [{lo[0]:.4g}, {hi[0]:.4g}] x [{lo[1]:.4g}, {hi[1]:.4g}], "
          f"area {pattern.area():.4g}")
    print(f"  pieces: {sheet.n_pieces}; boundary loops: {len(sheet.boundary_loops)} "
          f"({', '.join(str(len(loop)) for loop in sheet.boundary_loops)} vertices)")
    for k in range(sheet.n_pieces):  # the numbers a scene's "pieces" section uses
        v = np.flatnonzero(sheet.piece == k)
        plo, phi = pattern.rest[v].min(0), pattern.rest[v].max(0)
        print(f"    piece {k}: {v.size} vertices, [{plo[0]:.4g}, {phi[0]:.4g}] x "
              f"[{plo[1]:.4g}, {phi[1]:.4g}], first vertex {int(v[0])}")
    print(f"  texture: {pattern.texture or 'none'}; "
          f"edge length: {sheet.edge_rest_length.min():.3g} .. {sheet.edge_rest_length.max():.3g}")
    found = problems(sheet)
    print("  problems: " + ("none" if not found else ""))
    for line in found:
        print(f"    - {line}")
    return 0

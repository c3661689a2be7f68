"""Scene steps that assemble a net: ``fold`` creases, ``glue`` seams, and grab sets.

    {"fold": {"creases": "all" | [crease edge ids] | {"near": [x, y]},
              "fraction": 1.0, "frames": 60}}          # or "angle": degrees
    {"glue": {"seams": "all" | [seam ids] | [{"a": [P, Q], "b": [R, S]}], "frames": 40}}
    {"grab": {"path": [P, Q]}}          # the boundary path between P and Q
    {"grab": {"side_of": C}}            # every vertex on one side of crease line C

Crease edge ids index ``pattern.creases`` (one row per mesh edge on a crease line); a
crease line C is its index or ``{"near": [x, y]}``; seam ids index ``pattern.seams``,
and seams a step names by their ends come after them.  A fold moves each chosen
crease's target angle from where it is to ``fraction`` of its pattern angle (or to
``angle``, in the crease's own direction: a negative angle folds the other way;
creases the pattern holds at 0 stay flat) over ``frames`` frames; a glue step zips
each seam from its first end to its last over ``frames`` frames.  Glued seams stay
glued (after ``release`` too).  Everything is checked when the scene is loaded.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from paperpbd.constraints.crease import crease_constraints, crease_line_near, crease_side
from paperpbd.constraints.glue import boundary_path, seam_constraints, zip_activation
from paperpbd.errors import PaperpbdError
from paperpbd.pattern.marks import Seam


@dataclass
class Fold:
    rows: np.ndarray  # (R,) int64 rows of the crease kind this step drives
    fraction: float | None  # of each crease's pattern angle ...
    angle: float | None  # ... or this angle (radians), in each crease's direction
    frames: int
    iterations: int | None = None


@dataclass
class Glue:
    seams: list[int]  # seam ids (pattern.seams, then the scene's own)
    frames: int
    iterations: int | None = None


def _crease_rows(ctx) -> np.ndarray:
    """(C,) row of each pattern crease in the crease kind, -1 for free creases."""
    keep = ctx.pattern.creases.assignment != "F"
    rows = -np.ones(len(keep), np.int64)
    rows[keep] = np.arange(int(keep.sum()))
    return rows


def _crease_line(ref: Any, ctx, path: str) -> int:
    creases = ctx.pattern.creases
    n_lines = int(creases.line.max()) + 1 if len(creases) else 0
    if isinstance(ref, dict):
        ctx.check.keys(ref, path, required=("near",))
        return crease_line_near(ctx.pattern, ctx.check.vector(ref["near"], f"{path}.near", 2))
    if isinstance(ref, bool) or not isinstance(ref, int) or not 0 <= ref < n_lines:
        ctx.check.fail(path, f"expected a crease line 0..{n_lines - 1} or {{\"near\": [x, y]}}, "
                       f"got {json.dumps(ref)}")
    return int(ref)


def parse_fold(spec, ctx, path: str) -> Fold:
    c = ctx.check
    c.keys(spec, path, optional=("creases", "fraction", "angle", "frames", "iterations"))
    creases = ctx.pattern.creases
    if not len(creases):
        c.fail(path, f"the pattern {ctx.pattern.source} has no creases to fold")
    which = spec.get("creases", "all")
    rows_of = _crease_rows(ctx)
    if which == "all":
        chosen = np.arange(len(creases))
    elif isinstance(which, dict):
        line = _crease_line(which, ctx, f"{path}.creases")
        chosen = np.flatnonzero(creases.line == line)
    else:
        ids = c.list(which, f"{path}.creases", min_len=1)
        for i, e in enumerate(ids):
            if isinstance(e, bool) or not isinstance(e, int) or not 0 <= e < len(creases):
                c.fail(f"{path}.creases[{i}]", f"expected a crease edge 0..{len(creases) - 1}, "
                       f"got {json.dumps(e)}")
        chosen = np.asarray(ids, np.int64)
    rows = rows_of[chosen]
    rows = np.unique(rows[rows >= 0])  # free creases have nothing to drive
    if "angle" in spec and "fraction" in spec:
        c.fail(path, "give either 'fraction' or 'angle', not both")
    angle = None
    if "angle" in spec:
        angle = math.radians(c.number(spec["angle"], f"{path}.angle", -180.0, 180.0))
    fraction = None if angle is not None else c.number(spec.get("fraction", 1.0),
                                                       f"{path}.fraction", -1.0, 1.0)
    it = spec.get("iterations")
    ctx.folds = True
    return Fold(rows, fraction, angle, c.integer(spec.get("frames", 60), f"{path}.frames"),
                None if it is None else c.integer(it, f"{path}.iterations", 1))


def parse_glue(spec, ctx, path: str) -> Glue:
    c = ctx.check
    c.keys(spec, path, optional=("seams", "frames", "iterations"))
    which = spec.get("seams", "all")
    n_pattern = len(ctx.pattern.seams)
    if which == "all":
        if not n_pattern:
            c.fail(f"{path}.seams", f"the pattern {ctx.pattern.source} names no seams; "
                   "name them by their ends: [{\"a\": [P, Q], \"b\": [R, S]}]")
        ids = list(range(n_pattern))
    else:
        ids = []
        for i, s in enumerate(c.list(which, f"{path}.seams", min_len=1)):
            p = f"{path}.seams[{i}]"
            if isinstance(s, dict):
                c.keys(s, p, required=("a", "b"))
                ends = [[ctx.vertex(v, f"{p}.{side}[{j}]")
                         for j, v in enumerate(c.list(s[side], f"{p}.{side}", min_len=2))]
                        for side in ("a", "b")]
                try:
                    seam = Seam(boundary_path(ctx.sheet, ends[0], f"{p}.a"),
                                boundary_path(ctx.sheet, ends[1], f"{p}.b"), label=p)
                    seam_constraints(ctx.sheet, [seam])  # lengths, tearing: checked now
                except PaperpbdError as exc:
                    c.fail(p, str(exc))
                ids.append(n_pattern + len(ctx.seams))
                ctx.seams.append(seam)
            elif isinstance(s, int) and not isinstance(s, bool) and 0 <= s < n_pattern:
                ids.append(int(s))
            else:
                c.fail(p, f"expected a seam id 0..{n_pattern - 1} or {{\"a\": [P, Q], "
                       f"\"b\": [R, S]}}, got {json.dumps(s)}")
    it = spec.get("iterations")
    return Glue(ids, c.integer(spec.get("frames", 40), f"{path}.frames"),
                None if it is None else c.integer(it, f"{path}.iterations", 1))


def parse_grab_set(spec: dict, ctx, path: str) -> list[int]:
    """The vertices of ``{"path": [P, Q]}`` or ``{"side_of": C}``."""
    c = ctx.check
    c.keys(spec, path, optional=("path", "side_of"))
    if len(spec) != 1:
        c.fail(path, "expected one of 'path' or 'side_of'")
    try:
        if "path" in spec:
            ends = [ctx.vertex(v, f"{path}.path[{j}]")
                    for j, v in enumerate(c.list(spec["path"], f"{path}.path", min_len=2))]
            return [int(v) for v in boundary_path(ctx.sheet, ends, f"{path}.path")]
        line = _crease_line(spec["side_of"], ctx, f"{path}.side_of")
        return [int(v) for v in crease_side(ctx.pattern, line)]
    except PaperpbdError as exc:
        c.fail(path, str(exc))


def scene_constraints(pattern, sheet, seams: list[Seam]) -> tuple:
    """The row kinds a scene's simulator needs: its pattern's creases, and the glue of
    the pattern's seams followed by the scene's own."""
    kinds = []
    if (pattern.creases.assignment != "F").any():
        kinds.append(crease_constraints(sheet))
    all_seams = [*pattern.seams, *seams]
    if all_seams:
        kinds.append(seam_constraints(sheet, all_seams))
    return tuple(kinds)


def run_fold(step: Fold, sim, run) -> None:
    kind = sim.model.row("crease")
    start = sim.control.row_target["crease"].copy()
    full = kind.target[step.rows]
    if step.angle is not None:  # in each crease's own direction; creases held flat stay
        end = np.sign(full) * step.angle
    else:
        end = step.fraction * full
    frames = max(step.frames, 1)  # 0 frames: a jump, one frame at the end angle
    for f in range(1, frames + 1):
        t = start.copy()
        t[step.rows] = start[step.rows] + (end - start[step.rows]) * (f / frames)
        sim.set_row_target("crease", t)
        sim.step(step.iterations)
        run.frame_done(sim)


def run_glue(step: Glue, sim, run) -> None:
    kind = sim.model.row("glue")
    done = sim.control.row_scale["glue"].copy()
    frames = max(step.frames, 1)
    for f in range(1, frames + 1):
        on = zip_activation(kind, f / frames, seams=step.seams)
        sim.set_row_scale("glue", np.maximum(done, on))
        sim.step(step.iterations)
        run.frame_done(sim)

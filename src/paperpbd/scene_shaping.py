"""Scene steps ``cylinder`` and ``cone``, and the ``shape`` option of ``drag``: their
parsers and runners, which ``scene.STEP_KINDS`` names (the shaping itself is
``paperpbd.shaping``; this module only reads the scene's JSON and calls it).

    {"cylinder": {"a": {"near": [0, 0.125]}, "b": {"near": [1, 0.125]},
                  "distance": 0.0, "variant": "exact", "side": "out"}}
    {"cone": {"a": ..., "b": ..., "distance": 0.0, "variant": "exact",
              "apex": {"near": [0, 0]}}}
    {"drag": {"vertex": ..., "to": [...], "frames": 40, "shape": "cylinder"}}
    {"drag": {..., "shape": {"kind": "auto", "partner": ..., "variant": "paper"}}}

A shaping step writes the sheet's state and, where A or B is grabbed, moves its
target to where the shaping put it (the requested distance apart); a ``solve`` step
after it lets the solver clean up.  A shaped drag re-applies the shaping every frame
(from the state the drag started from, with A and B on their current targets) and
then runs the frame's solver iterations.  ``auto`` is resolved when the scene is
loaded (``shaping.auto.choose_shape``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from paperpbd.shaping import (
    SIDES,
    VARIANTS,
    choose_shape,
    shape_frames,
    shape_simulator,
)

SHAPE_KINDS = ("cylinder", "cone", "auto")


@dataclass
class ShapeStep:
    kind: str  # "cylinder" or "cone" (auto already resolved)
    a: int
    b: int
    distance: float
    variant: str = "exact"
    side: str = "out"
    apex: Any = None  # a vertex, a pattern point (x, y), or None (searched)
    requested: str = ""  # what the scene asked for (e.g. "auto")
    frames: int = 0  # 0: shape once; n: close A-B over n solver frames
    iterations: int | None = None  # solver iterations per frame (frames > 0)
    infos: list = field(default_factory=list)  # what each application chose
    region: np.ndarray | None = None  # (R,) vertices a cone is limited to; None: all


@dataclass
class DragShape:
    """How a drag re-shapes the sheet: the dragged vertex is B, ``partner`` is A."""

    kind: str
    partner: int
    variant: str = "exact"
    side: str = "out"
    apex: int | None = None
    requested: str = ""


def _common(spec: dict, ctx, path: str) -> tuple[str, str, Any]:
    c = ctx.check
    variant = c.string(spec.get("variant", "exact"), f"{path}.variant", VARIANTS)
    side = c.string(spec.get("side", "out"), f"{path}.side", SIDES)
    apex = spec.get("apex")
    if isinstance(apex, list):  # a point of the pattern plane (off the sheet: a frustum)
        apex = tuple(float(v) for v in c.vector(apex, f"{path}.apex", 2))
    elif apex is not None:
        apex = ctx.vertex(apex, f"{path}.apex")
    return variant, side, apex


def _region(spec: Any, ctx, path: str) -> np.ndarray:
    """(R,) int64 vertices of a cone's ``region``: a list of vertex references, or
    ``{"around": VERTEX, "rings": n}`` (n >= 1 rings of faces around one vertex)."""
    from paperpbd.shaping.cone import ring_region

    c = ctx.check
    if isinstance(spec, dict):
        c.keys(spec, path, required=("around",), optional=("rings",))
        v = ctx.vertex(spec["around"], f"{path}.around")
        rings = c.integer(spec.get("rings", 1), f"{path}.rings", 1)
        return np.flatnonzero(ring_region(ctx.sheet, v, rings))
    if not isinstance(spec, list):
        c.fail(path, "expected a list of vertices or {\"around\": VERTEX, \"rings\": n}, "
               f"got {type(spec).__name__}")
    refs = c.list(spec, path, min_len=3)
    return np.unique([ctx.vertex(r, f"{path}[{i}]") for i, r in enumerate(refs)])


def _resolve(kind: str, ctx, a: int, b: int, apex: int | None, path: str) -> str:
    if a == b:
        ctx.check.fail(path, f"a and b are the same vertex ({a})")
    if kind != "auto":
        return kind
    return "cone" if apex is not None else choose_shape(ctx.sheet, a, b)


def parse_shape_step(kind: str):
    """The parser of the ``cylinder`` (or ``cone``) step."""
    def parse(spec: Any, ctx, path: str) -> ShapeStep:
        c = ctx.check
        c.keys(spec, path, required=("a", "b"),
               optional=("distance", "variant", "side", "frames", "iterations")
               + (("apex", "region") if kind != "cylinder" else ()))
        a, b = ctx.vertex(spec["a"], f"{path}.a"), ctx.vertex(spec["b"], f"{path}.b")
        dist = c.number(spec.get("distance", 0.0), f"{path}.distance", 0)
        variant, side, apex = _common(spec, ctx, path)
        frames = c.integer(spec.get("frames", 0), f"{path}.frames", 0)
        if frames:
            ctx.require_grabbed(a, f"{path}.a")
            ctx.require_grabbed(b, f"{path}.b")
        region = None
        if "region" in spec:
            region = _region(spec["region"], ctx, f"{path}.region")
            if frames:
                c.fail(f"{path}.region", "a region-limited cone is applied at once "
                       "(frames 0); follow it with a solve")
            for name, v in (("a", a), ("b", b)):
                if v not in region:
                    c.fail(f"{path}.region", f"{name} (vertex {v}) is outside the region "
                           f"({len(region)} vertices); widen it (more rings)")
            if apex is None and isinstance(spec["region"], dict):
                apex = ctx.vertex(spec["region"]["around"], f"{path}.region.around")
        it = spec.get("iterations")
        return ShapeStep(_resolve(kind, ctx, a, b, apex, path), a, b, dist, variant, side,
                         apex, kind, frames=frames,
                         iterations=None if it is None else c.integer(it, f"{path}.iterations",
                                                                      1), region=region)
    return parse


def run_shape_step(step: ShapeStep, sim, run) -> None:
    """Run a ``cylinder`` or ``cone`` step."""
    if step.frames:
        return _run_frames(step, sim, run)
    info = shape_simulator(
        sim, step.kind, step.a, step.b, distance=step.distance, variant=step.variant,
        side=step.side, **({"apex": step.apex, "region": step.region}
                           if step.kind == "cone" else {}))
    step.infos.append(info)
    _record(run, info)


def _run_frames(step: ShapeStep, sim, run) -> None:
    """Close A-B to the step's distance over its frames, about their midpoint."""
    ta0, tb0 = sim.control.target_of(step.a).copy(), sim.control.target_of(step.b).copy()
    mid, d = 0.5 * (ta0 + tb0), tb0 - ta0
    norm = np.linalg.norm(d)
    u = d / norm if norm > 0 else np.r_[sim.sheet.rest[step.b] - sim.sheet.rest[step.a], 0.0]
    u = u / np.linalg.norm(u)
    ta1, tb1 = mid - 0.5 * step.distance * u, mid + 0.5 * step.distance * u

    def targets_at(f):
        w = f / step.frames
        sim.set_target(step.a, ta0 + w * (ta1 - ta0))
        sim.set_target(step.b, tb0 + w * (tb1 - tb0))
        return sim.control.target_of(step.a), sim.control.target_of(step.b)

    _shape_frames(run, step.kind, step.a, step.b, step.variant, step.side, step.apex,
                  step.frames, step.iterations, targets_at)


def _record(run, info: dict) -> None:
    if not hasattr(run, "shapings"):
        run.shapings = []
    run.shapings.append({k: v for k, v in info.items() if isinstance(v, (int, float, str))})


def parse_drag_shape(spec: dict, ctx, path: str, vertex: int) -> DragShape | None:
    """The drag's ``shape`` option (None without one)."""
    if "shape" not in spec:
        return None
    c = ctx.check
    raw = spec["shape"]
    p = f"{path}.shape"
    if isinstance(raw, str):
        raw = {"kind": raw}
    c.keys(raw, p, required=("kind",), optional=("partner", "variant", "side", "apex"))
    kind = c.string(raw["kind"], f"{p}.kind", SHAPE_KINDS)
    if "partner" in raw:
        partner = ctx.vertex(raw["partner"], f"{p}.partner")
        ctx.require_grabbed(partner, f"{p}.partner")
    else:
        others = [v for v in ctx.grabbed if v != vertex]
        if len(others) != 1:
            c.fail(p, f"with {len(others)} other grabbed vertices the partner is ambiguous; "
                   "name it with {\"kind\": ..., \"partner\": VERTEX}")
        partner = others[0]
    variant, side, apex = _common(raw, ctx, p)
    return DragShape(_resolve(kind, ctx, partner, vertex, apex, p), partner, variant, side,
                     apex, kind)


def run_shaped_drag(step, sim, run) -> None:
    """A drag whose frames are shaped first (see the module docstring)."""
    shape: DragShape = step.shape
    start = sim.control.target_of(step.vertex).copy()
    frames = max(int(step.frames), 1)

    def targets_at(f):
        sim.set_target(step.vertex, start + (step.to - start) * (f / frames))
        return sim.control.target_of(shape.partner), sim.control.target_of(step.vertex)

    _shape_frames(run, shape.kind, shape.partner, step.vertex, shape.variant, shape.side,
                  shape.apex, frames, step.iterations, targets_at)


def _shape_frames(run, kind, a, b, variant, side, apex, frames, iterations,
                  targets_at) -> None:
    """``shaping.shape_frames`` on the run's simulator, each frame recorded."""
    info = shape_frames(run.sim, kind, a, b, variant, side, apex, frames, iterations,
                        targets_at, on_frame=run.frame_done)
    _record(run, info)

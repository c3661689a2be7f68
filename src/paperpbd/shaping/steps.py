"""Scene steps ``cylinder`` and ``cone``, and the ``shape`` option of ``drag``.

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

from paperpbd import scene as _scene
from paperpbd.errors import PaperpbdError, SceneError
from paperpbd.shaping import shape as apply_shape
from paperpbd.shaping.auto import choose_shape
from paperpbd.shaping.common import SIDES, VARIANTS, influence_range, is_flat, lift
from paperpbd.shaping.cone import cone_map, find_apex
from paperpbd.shaping.cylinder import roll_map
from paperpbd.shaping.multicone import Continuation

SHAPE_KINDS = ("cylinder", "cone", "auto")


@dataclass
class ShapeStep:
    kind: str  # "cylinder" or "cone" (auto already resolved)
    a: int
    b: int
    distance: float
    variant: str = "exact"
    side: str = "out"
    apex: int | None = None
    requested: str = ""  # what the scene asked for (e.g. "auto")
    frames: int = 0  # 0: shape once; n: close A-B over n solver frames
    iterations: int | None = None  # solver iterations per frame (frames > 0)
    infos: list = field(default_factory=list)  # what each application chose


@dataclass
class DragShape:
    """How a drag re-shapes the sheet: the dragged vertex is B, ``partner`` is A."""

    kind: str
    partner: int
    variant: str = "exact"
    side: str = "out"
    apex: int | None = None
    requested: str = ""


def _common(spec: dict, ctx, path: str) -> tuple[str, str, int | None]:
    c = ctx.check
    variant = c.string(spec.get("variant", "exact"), f"{path}.variant", VARIANTS)
    side = c.string(spec.get("side", "out"), f"{path}.side", SIDES)
    apex = ctx.vertex(spec["apex"], f"{path}.apex") if spec.get("apex") is not None else None
    return variant, side, apex


def _resolve(kind: str, ctx, a: int, b: int, apex: int | None, path: str) -> str:
    if a == b:
        ctx.check.fail(path, f"a and b are the same vertex ({a})")
    if kind != "auto":
        return kind
    return "cone" if apex is not None else choose_shape(ctx.sheet, a, b)


def _parse(kind: str):
    def parse(spec: Any, ctx, path: str) -> ShapeStep:
        c = ctx.check
        c.keys(spec, path, required=("a", "b"),
               optional=("distance", "variant", "side", "frames", "iterations")
               + (("apex",) if kind != "cylinder" else ()))
        a, b = ctx.vertex(spec["a"], f"{path}.a"), ctx.vertex(spec["b"], f"{path}.b")
        dist = c.number(spec.get("distance", 0.0), f"{path}.distance", 0)
        variant, side, apex = _common(spec, ctx, path)
        frames = c.integer(spec.get("frames", 0), f"{path}.frames", 0)
        if frames:
            ctx.require_grabbed(a, f"{path}.a")
            ctx.require_grabbed(b, f"{path}.b")
        it = spec.get("iterations")
        return ShapeStep(_resolve(kind, ctx, a, b, apex, path), a, b, dist, variant, side,
                         apex, kind, frames=frames,
                         iterations=None if it is None else c.integer(it, f"{path}.iterations",
                                                                      1))
    return parse


def _run(step: ShapeStep, sim, run) -> None:
    if step.frames:
        return _run_frames(step, sim, run)
    info = _or_scene_error(run, step.kind, lambda: shape_simulator(
        sim, step.kind, step.a, step.b, distance=step.distance, variant=step.variant,
        side=step.side, **({"apex": step.apex} if step.kind == "cone" else {})))
    step.infos.append(info)
    _record(run, info)


def shape_simulator(sim, kind: str, a: int, b: int, **kw) -> dict:
    """Shape a simulator's sheet in place (``Simulator.cylinder`` / ``.cone`` and the
    scene steps): new positions, grabbed A and B retargeted to where the shape put them,
    other grabbed vertices carried along on a bent sheet.  Returns the shaping's info."""
    res = apply_shape(kind, sim.sheet, sim.positions, a, b, **kw)
    if res.info.get("mode") == "composed":
        carry_targets(sim, res.positions, (a, b))
    sim.state.positions[:] = res.positions
    _retarget(sim, a, res.targets[0])
    _retarget(sim, b, res.targets[1])
    return res.info


def _run_frames(step: ShapeStep, sim, run) -> None:
    """Close A-B to the step's distance over its frames, about their midpoint."""
    ta0, tb0 = sim.state.target_of(step.a).copy(), sim.state.target_of(step.b).copy()
    mid, d = 0.5 * (ta0 + tb0), tb0 - ta0
    norm = np.linalg.norm(d)
    u = d / norm if norm > 0 else np.r_[sim.sheet.rest[step.b] - sim.sheet.rest[step.a], 0.0]
    u = u / np.linalg.norm(u)
    ta1, tb1 = mid - 0.5 * step.distance * u, mid + 0.5 * step.distance * u

    def targets_at(f):
        w = f / step.frames
        sim.set_target(step.a, ta0 + w * (ta1 - ta0))
        sim.set_target(step.b, tb0 + w * (tb1 - tb0))
        return sim.state.target_of(step.a), sim.state.target_of(step.b)

    shape_frames(sim, run, step.kind, step.a, step.b, step.variant, step.side, step.apex,
                 step.frames, step.iterations, targets_at)


def _retarget(sim, v: int, target: np.ndarray) -> None:
    if v in sim.state.grabbed:
        sim.set_target(v, target)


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
    start = sim.state.target_of(step.vertex).copy()
    frames = max(int(step.frames), 1)

    def targets_at(f):
        sim.set_target(step.vertex, start + (step.to - start) * (f / frames))
        return sim.state.target_of(shape.partner), sim.state.target_of(step.vertex)

    shape_frames(sim, run, shape.kind, shape.partner, step.vertex, shape.variant, shape.side,
                 shape.apex, frames, step.iterations, targets_at)


def shape_frames(sim, run, kind, a, b, variant, side, apex, frames, iterations,
                 targets_at) -> None:
    """Shape, step the solver and record a frame, ``frames`` times; ``targets_at(f)``
    sets and returns the targets of A and B at frame f (1..frames).

    On a flat sheet every frame places the shape afresh with A and B on their targets;
    on a bent sheet the shape advances by continuation (``multicone.Continuation``).
    """
    sheet = sim.sheet
    search = None
    if kind == "cone" and apex is None:
        apex, search = _or_scene_error(run, kind, lambda: find_apex(sheet, a, b))
    cont = None
    base = sim.positions.copy()
    if not is_flat(sheet, base):
        mask = influence_range(sheet, apex) if kind == "cone" else \
            np.ones(sheet.n_vertices, bool)
        # the exact map starts from where A and B are now (a bent sheet may have closed
        # or opened the gap already); the paper's moves are added in full, from flat
        d0 = float(np.linalg.norm(base[b] - base[a]))
        start = lift(sheet.rest) if variant == "paper" else _or_scene_error(
            run, kind, lambda: _flat_map(kind, sheet, a, b, d0, apex, variant, side))[0]
        cont = Continuation(sheet, mask, start, sim.positions)
    info = {}
    for f in range(1, frames + 1):
        targets = np.stack(targets_at(f))
        if cont is None:
            res = _or_scene_error(run, kind, lambda: apply_shape(
                kind, sheet, base, a, b, targets=targets, variant=variant,  # noqa: B023
                side=side, reference=sim.positions,
                **({"apex": apex} if kind == "cone" else {})))
            new, info = res.positions, res.info
        else:
            dist = float(np.linalg.norm(targets[1] - targets[0]))
            flat_map, info = _or_scene_error(run, kind, lambda: _flat_map(
                kind, sheet, a, b, dist, apex, variant, side))  # noqa: B023 - called at once
            new, worst = cont.advance(sim.positions, flat_map)
            info = dict(info, mode="continued", correction_strain=worst)
            carry_targets(sim, new, (a, b))
        sim.state.positions[:] = new
        sim.step(iterations)
        run.frame_done(sim)
    if search is not None:  # the frames were given the apex found here
        info = dict(info, apex_rule=search["rule"], paper_apex=search["paper_apex"])
    _record(run, info)


def _flat_map(kind, sheet, a, b, distance, apex, variant, side):
    if kind == "cone":
        return cone_map(sheet, a, b, apex, distance, variant, side)
    return roll_map(sheet, a, b, distance, variant, side)


def _or_scene_error(run, kind, fn):
    try:
        return fn()
    except PaperpbdError as exc:
        raise SceneError(f"{run.scene.source}: {kind}: {exc}") from None


def carry_targets(sim, new: np.ndarray, exclude=()) -> None:
    """Grabbed vertices (other than ``exclude``) that a shaping moved take their new
    positions as targets; vertices held at one spot (a join) stay together, at the mean
    of their new positions."""
    g, t = sim.state.grabbed, sim.state.targets
    keep = ~np.isin(g, np.asarray(exclude, np.int64))
    if not keep.any():
        return
    scale = 1e-9 * sim.sheet.size
    key = np.round(t[keep] / scale).astype(np.int64)
    _, group = np.unique(key, axis=0, return_inverse=True)
    group = group.ravel()
    idx = np.flatnonzero(keep)
    for k in range(group.max() + 1):
        members = idx[group == k]
        sim.state.targets[members] = new[g[members]].mean(0)


_scene.STEP_KINDS["cylinder"] = _scene.StepKind(_parse("cylinder"), _run)
_scene.STEP_KINDS["cone"] = _scene.StepKind(_parse("cone"), _run)

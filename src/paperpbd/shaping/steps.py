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
from paperpbd.shaping.common import SIDES, VARIANTS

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
               optional=("distance", "variant", "side") + (("apex",) if kind != "cylinder"
                                                           else ()))
        a, b = ctx.vertex(spec["a"], f"{path}.a"), ctx.vertex(spec["b"], f"{path}.b")
        dist = c.number(spec.get("distance", 0.0), f"{path}.distance", 0)
        variant, side, apex = _common(spec, ctx, path)
        return ShapeStep(_resolve(kind, ctx, a, b, apex, path), a, b, dist, variant, side,
                         apex, kind)
    return parse


def _run(step: ShapeStep, sim, run) -> None:
    try:
        res = apply_shape(step.kind, sim.sheet, sim.positions, step.a, step.b,
                          distance=step.distance, variant=step.variant, side=step.side,
                          **({"apex": step.apex} if step.kind == "cone" else {}))
    except PaperpbdError as exc:
        raise SceneError(f"{run.scene.source}: {step.kind}: {exc}") from None
    sim.state.positions[:] = res.positions
    _retarget(sim, step.a, res.targets[0])
    _retarget(sim, step.b, res.targets[1])
    step.infos.append(res.info)
    _record(run, res.info)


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
    base = sim.positions.copy()
    start = sim.state.target_of(step.vertex).copy()
    frames = max(int(step.frames), 1)
    for f in range(1, frames + 1):
        sim.set_target(step.vertex, start + (step.to - start) * (f / frames))
        targets = np.stack([sim.state.target_of(shape.partner), sim.state.target_of(step.vertex)])
        try:
            res = apply_shape(shape.kind, sim.sheet, base, shape.partner, step.vertex,
                              targets=targets, variant=shape.variant, side=shape.side,
                              reference=sim.positions,
                              **({"apex": shape.apex} if shape.kind == "cone" else {}))
        except PaperpbdError as exc:
            raise SceneError(f"{run.scene.source}: drag shape {shape.kind}: {exc}") from None
        sim.state.positions[:] = res.positions
        sim.step(step.iterations)
        run.frame_done(sim)
    _record(run, res.info)


_scene.STEP_KINDS["cylinder"] = _scene.StepKind(_parse("cylinder"), _run)
_scene.STEP_KINDS["cone"] = _scene.StepKind(_parse("cone"), _run)

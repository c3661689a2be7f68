"""Shaping a Simulator's sheet: the shapings of this package applied through the
simulator's API (``set_positions``, ``set_target``, ``step``), never its state.

    import paperpbd as pp
    from paperpbd.shaping import shape_simulator
    sim = pp.Simulator(sheet)
    sim.grab([a, b])
    shape_simulator(sim, "cylinder", a, b, distance=0.0)   # or "cone", "auto"
    sim.solve()

The simulator does not know this module (shaping sits above it in the layers).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from paperpbd.shaping.auto import shape as apply_shape
from paperpbd.shaping.common import influence_range, is_flat, keep_other_pieces, lift
from paperpbd.shaping.cone import cone_map, find_apex
from paperpbd.shaping.cylinder import roll_map
from paperpbd.shaping.multicone import Continuation
from paperpbd.simulator import Simulator


def shape_simulator(sim: Simulator, kind: str, a: int, b: int, distance: float = 0.0,
                    **kw) -> dict:
    """Shape a simulator's sheet in place so that A and B end ``distance`` apart:
    ``kind`` is ``cylinder``, ``cone`` or ``auto`` (``shaping.shape``; ``kw`` are its
    other options: variant, side, apex).

    The sheet takes the shaped positions; grabbed A and B are retargeted to where the
    shape put them (the requested distance apart), other grabbed vertices are carried
    along on a bent sheet.  The solver cleans up on the next step or solve.  Returns
    the shaping's info dict."""
    res = apply_shape(kind, sim.sheet, sim.positions, a, b, distance=distance, **kw)
    if res.info.get("mode") in ("composed", "region"):  # other grabs moved with the sheet
        carry_targets(sim, res.positions, (a, b))
    sim.set_positions(res.positions)
    _retarget(sim, a, res.targets[0])
    _retarget(sim, b, res.targets[1])
    return res.info


def shape_frames(sim: Simulator, kind: str, a: int, b: int, variant: str, side: str,
                 apex: int | None, frames: int, iterations: int | None,
                 targets_at: Callable[[int], tuple[np.ndarray, np.ndarray]],
                 on_frame: Callable[[Simulator], None] | None = None) -> dict:
    """Shape, step the solver and report a frame, ``frames`` times; ``targets_at(f)``
    sets and returns the targets of A and B at frame f (1..frames).  Returns the last
    frame's shaping info (with the apex rule when the apex was searched here).

    On a flat sheet every frame places the shape afresh with A and B on their targets;
    on a bent sheet the shape advances by continuation (``multicone.Continuation``).
    Raises ShapingError where the shape cannot be made.
    """
    sheet = sim.sheet
    search = None
    if kind == "cone" and apex is None:
        apex, search = find_apex(sheet, a, b)
    cont = None
    base = sim.positions.copy()
    if not is_flat(sheet, base, piece=sheet.piece[a]):
        # an apex point (off the sheet) has no influence range of its own: all of it
        mask = influence_range(sheet, apex) if kind == "cone" and np.ndim(apex) == 0 else \
            np.ones(sheet.n_vertices, bool)
        # the exact map starts from where A and B are now (a bent sheet may have closed
        # or opened the gap already); the paper's moves are added in full, from flat
        d0 = float(np.linalg.norm(base[b] - base[a]))
        start = lift(sheet.rest) if variant == "paper" else \
            flat_map(kind, sheet, a, b, d0, apex, variant, side)[0]
        cont = Continuation(sheet, mask, start, sim.positions)
    info = {}
    for f in range(1, frames + 1):
        targets = np.stack(targets_at(f))
        if cont is None:
            res = apply_shape(kind, sheet, base, a, b, targets=targets, variant=variant,
                              side=side, reference=sim.positions,
                              **({"apex": apex} if kind == "cone" else {}))
            # other pieces as the solver left them this frame, not as the step began
            new, info = keep_other_pieces(sheet, sim.positions, res.positions,
                                          sheet.piece[a]), res.info
        else:
            dist = float(np.linalg.norm(targets[1] - targets[0]))
            shape, info = flat_map(kind, sheet, a, b, dist, apex, variant, side)
            new, worst = cont.advance(sim.positions, shape)
            new = keep_other_pieces(sheet, sim.positions, new, sheet.piece[a])
            info = dict(info, mode="continued", correction_strain=worst)
            carry_targets(sim, new, (a, b))
        sim.set_positions(new)
        sim.step(iterations)
        if on_frame is not None:
            on_frame(sim)
    if search is not None:  # the frames were given the apex found here
        info = dict(info, apex_rule=search["rule"], paper_apex=search["paper_apex"])
    return info


def flat_map(kind: str, sheet, a: int, b: int, distance: float, apex: int | None,
             variant: str, side: str) -> tuple[np.ndarray, dict]:
    """The cone's or the cylinder's flat map (N, 3) and its info (``cone_map``,
    ``roll_map``)."""
    if kind == "cone":
        return cone_map(sheet, a, b, apex, distance, variant, side)
    return roll_map(sheet, a, b, distance, variant, side)


def carry_targets(sim: Simulator, new: np.ndarray, exclude=()) -> None:
    """Grabbed vertices (other than ``exclude``) that a shaping moved take their new
    positions ``new`` (N, 3) as targets; vertices held at one spot (a join) stay
    together, at the mean of their new positions."""
    g, t = sim.control.grabbed, sim.control.targets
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
        target = new[g[members]].mean(0)
        for v in g[members]:
            sim.set_target(int(v), target)


def _retarget(sim: Simulator, v: int, target: np.ndarray) -> None:
    if v in sim.control.grabbed:
        sim.set_target(v, target)

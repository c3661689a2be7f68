"""Scene steps that assemble a net: ``fold`` creases, ``glue`` seams, and grab sets.

    {"fold": {"creases": "all" | [crease edge ids] | {"near": [x, y]},
              "fraction": 1.0, "frames": 60}}          # or "angle": degrees
    {"glue": {"seams": "all" | [seam ids] | [{"a": [P, Q], "b": [R, S]}], "frames": 40}}
    {"grab": {"path": [P, Q]}}          # the boundary path between P and Q
    {"grab": {"side_of": C}}            # every vertex on one side of crease line C
    {"move": {"vertices": SET, "rotate": {"axis": [P, Q], "angle": 90}, "frames": 20}}
    "pieces": [{"piece": 0, "translate": [...], "rotate": {...}, "texture": "a.png"}]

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
from pathlib import Path
from typing import Any

import numpy as np

from paperpbd.constraints.crease import crease_constraints, crease_line_near, crease_side
from paperpbd.constraints.glue import (
    GLUE_SEAM,
    boundary_path,
    seam_constraints,
    zip_activation,
)
from paperpbd.core.geometry import rigid_align
from paperpbd.errors import PaperpbdError, SceneError
from paperpbd.pattern.marks import Seam
from paperpbd.pattern.pattern import NEAR_LIMIT
from paperpbd.shaping import rigid_fold
from paperpbd.solvers.base import residual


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
        p = ctx.check.vector(ref["near"], f"{path}.near", 2)
        line, d = crease_line_near(ctx.pattern, p)
        if d > NEAR_LIMIT * ctx.pattern.size:
            ctx.check.fail(path, f"no crease line near {p.tolist()}: the nearest (line "
                           f"{line}) passes {d:.3g} away, more than {NEAR_LIMIT:g} of the "
                           f"sheet size {ctx.pattern.size:.3g}")
        return line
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
                except SceneError:
                    raise  # says its file and key already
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
        try:
            return [int(v) for v in crease_side(ctx.pattern, line)]
        except PaperpbdError:
            # a marks file keeps each crease edge as its own line: try the straight
            # chain of crease edges through this one (the line as it was drawn)
            merged = straight_crease_line(ctx.pattern.creases, ctx.pattern.rest, line)
            if merged is None:
                raise
            return [int(v) for v in crease_side(ctx.pattern, line, merged)]
    except SceneError:
        raise  # says its file and key already
    except PaperpbdError as exc:
        c.fail(path, str(exc))


#: sine of the angle below which two crease edges count as one straight line
STRAIGHT_SINE = 1e-9


def straight_crease_line(creases, rest: np.ndarray, line: int):
    """``creases`` with every crease edge on the straight chain through crease line
    ``line`` (edges connected end to end, collinear with it) relabelled as ``line``;
    None when the chain adds nothing."""
    from dataclasses import replace

    rest = np.asarray(rest, np.float64)
    e = np.asarray(creases.edges, np.int64)
    sel = creases.line == line
    d = rest[e[sel][0, 1]] - rest[e[sel][0, 0]]
    d = d / np.linalg.norm(d)
    de = rest[e[:, 1]] - rest[e[:, 0]]
    de = de / np.linalg.norm(de, axis=1)[:, None]
    p0 = rest[e[sel][0, 0]]
    on = (np.abs(de[:, 0] * d[1] - de[:, 1] * d[0]) < STRAIGHT_SINE) & \
        (np.abs((rest[e[:, 0]] - p0) @ np.array([-d[1], d[0]])) <
         STRAIGHT_SINE * max(float(np.ptp(rest, axis=0).max()), 1e-300))
    chain = sel.copy()
    while True:  # grow along shared end vertices
        ends = np.unique(e[chain].ravel())
        grow = on & ~chain & np.isin(e, ends).any(axis=1)
        if not grow.any():
            break
        chain |= grow
    if chain.sum() == sel.sum():
        return None
    lines = np.array(creases.line, np.int64)
    lines[chain] = line
    return replace(creases, line=lines)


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
    glued = "glue" in sim.control.row_scale and (sim.control.row_scale["glue"] > 0).any()
    turns = step.rows[end != start[step.rows]]
    motion = None if glued else rigid_fold.plan(sim.sheet, kind, turns, sim.control.grabbed)
    regions = rigid_fold.RegionMotion(sim.sheet, kind, turns) if turns.size else None
    before = None
    for f in range(1, frames + 1):
        t = start.copy()
        t[step.rows] = start[step.rows] + (end - start[step.rows]) * (f / frames)
        sim.set_row_target("crease", t)
        now = sim.positions.copy()
        turned = None if motion is None else motion.apply(now, t)
        if turned is None and before is not None and regions is not None:
            turned = regions.continued(before, now)  # the last frame's motion, again
            # ... where it brings the sheet nearer this frame's targets: regions that do
            # not move rigidly (hypar.svg's twisting strips) were carried into a strain
            # that grew frame by frame (6.5 after 33 frames, against 0.58 without)
            if turned is not None and not residual(sim.solver, turned, sim.control) \
                    < residual(sim.solver, now, sim.control):
                turned = None
        if turned is not None:  # the frame starts from the fold's rigid motion
            sim.set_positions(turned)
        sim.step(step.iterations)
        before = now
        run.frame_done(sim)


def bring_pieces_together(sim, rows: np.ndarray) -> None:
    """What a papercrafter does before gluing a loose piece: carry it rigidly to where
    its seam meets its partner.  Each piece that nothing holds and that the glue rows
    ``rows`` join to a piece already in place (a grabbed piece, or one carried here
    before it) moves by the rigid motion that best fits its glued points onto their
    partner points; pieces are taken outwards from the held ones.  Without it, hard
    glue rows switched on between pieces laid out apart jump the solver (a 4-piece
    224-face net: 0.55 edge lengths off after 2000 iterations)."""
    kind = sim.model.row("glue")
    piece, x = sim.sheet.piece, sim.positions.copy()
    v = kind.verts[rows]
    w = kind.params[rows, :3]
    own = piece[v[:, 0]]
    partner_piece = piece[v[:, 1]]
    placed = set(np.unique(piece[sim.control.grabbed]).tolist())
    placed |= set(np.unique(own[sim.control.row_scale["glue"][rows] > 0]).tolist())
    loose = set(np.unique(np.r_[own, partner_piece]).tolist()) - placed
    moved = False
    while loose:
        progress = False
        for p in sorted(loose):
            # rows of piece p glued onto a placed piece, in either direction
            mine = (own == p) & np.isin(partner_piece, list(placed))
            theirs = (partner_piece == p) & np.isin(own, list(placed))
            if not (mine.any() or theirs.any()):
                continue
            src = np.r_[x[v[mine, 0]], (w[theirs, :, None] * x[v[theirs, 1:]]).sum(1)]
            dst = np.r_[(w[mine, :, None] * x[v[mine, 1:]]).sum(1), x[v[theirs, 0]]]
            verts = np.flatnonzero(piece == p)
            x[verts] = rigid_align(src, dst, x[verts])
            placed.add(p)
            loose.discard(p)
            progress = moved = True
        if not progress:
            break
    if moved:
        sim.set_positions(x)


def run_glue(step: Glue, sim, run) -> None:
    kind = sim.model.row("glue")
    bring_pieces_together(sim, np.flatnonzero(np.isin(
        kind.params[:, GLUE_SEAM].astype(np.int64), step.seams)))
    done = sim.control.row_scale["glue"].copy()
    frames = max(step.frames, 1)
    for f in range(1, frames + 1):
        on = zip_activation(kind, f / frames, seams=step.seams)
        sim.set_row_scale("glue", np.maximum(done, on))
        sim.step(step.iterations)
        run.frame_done(sim)


# ---------------------------------------------------------------------------- move


@dataclass
class Move:
    """Move a vertex set rigidly: rotate (about a hinge line through two vertices, or an
    axis through a point), then translate, interpolated over ``frames`` frames."""

    vertices: np.ndarray  # (V,) int64
    translate: np.ndarray  # (3,)
    angle: float  # radians (0: no rotation)
    axis: np.ndarray | None  # (3,) unit axis, or None with ``hinge``
    hinge: tuple[int, int] | None  # two vertices: the axis through their positions
    about: np.ndarray | None  # (3,) a point of the axis; None: the set's centroid
    frames: int
    iterations: int | None = None


def _vertex_set(spec, ctx, path: str) -> list[int]:
    if isinstance(spec, dict):
        return parse_grab_set(spec, ctx, path)
    refs = ctx.check.list(spec, path, min_len=1)
    return [ctx.vertex(r, f"{path}[{i}]") for i, r in enumerate(refs)]


def parse_move(spec, ctx, path: str) -> Move:
    c = ctx.check
    c.keys(spec, path, required=("vertices",),
           optional=("translate", "rotate", "frames", "iterations"))
    if "translate" not in spec and "rotate" not in spec:
        c.fail(path, "give 'translate', 'rotate' or both")
    vs = sorted(set(_vertex_set(spec["vertices"], ctx, f"{path}.vertices")))
    translate = c.vector(spec["translate"], f"{path}.translate") if "translate" in spec \
        else np.zeros(3)
    angle, axis, hinge, about = 0.0, None, None, None
    if "rotate" in spec:
        p = f"{path}.rotate"
        rot = c.keys(spec["rotate"], p, required=("axis", "angle"), optional=("about",))
        angle = math.radians(c.number(rot["angle"], f"{p}.angle", -360.0, 360.0))
        ax = rot["axis"]
        if isinstance(ax, list) and len(ax) == 2:  # two vertex references: a hinge line
            hinge = (ctx.vertex(ax[0], f"{p}.axis[0]"), ctx.vertex(ax[1], f"{p}.axis[1]"))
            if hinge[0] == hinge[1]:
                c.fail(f"{p}.axis", f"the hinge line needs two different vertices, got "
                       f"{hinge[0]} twice")
            if "about" in rot:
                c.fail(f"{p}.about", "a hinge line [P, Q] already fixes the axis; "
                       "'about' goes with a direction [ax, ay, az]")
        else:
            if not isinstance(ax, list) or len(ax) != 3:
                c.fail(f"{p}.axis", "expected two vertex references [P, Q] (a hinge line) or "
                       f"a direction [ax, ay, az], got {json.dumps(ax)}")
            axis = c.vector(ax, f"{p}.axis")
            norm = float(np.linalg.norm(axis))
            if norm == 0.0:
                c.fail(f"{p}.axis", "the axis direction is zero")
            axis = axis / norm
            if "about" in rot:
                about = c.vector(rot["about"], f"{p}.about")
    for v in vs:
        ctx.grabbed.setdefault(v, path)
        ctx.released.pop(v, None)
    it = spec.get("iterations")
    return Move(np.asarray(vs, np.int64), translate, angle, axis, hinge, about,
                c.integer(spec.get("frames", 20), f"{path}.frames"),
                None if it is None else c.integer(it, f"{path}.iterations", 1))


def run_move(step: Move, sim, run) -> None:
    from paperpbd.core.geometry import axis_angle

    vs = step.vertices
    new = vs[~np.isin(vs, sim.control.grabbed)]
    if new.size:
        sim.grab(new)  # where they are now
    start = np.array([sim.control.target_of(int(v)) for v in vs])
    if step.hinge is not None:  # the hinge line through the two vertices as they are now
        p, q = sim.positions[step.hinge[0]], sim.positions[step.hinge[1]]
        axis, about = q - p, p.copy()
        norm = float(np.linalg.norm(axis))
        if norm <= 1e-12 * sim.sheet.size:
            raise SceneError(f"{run.scene.source}: move: the hinge vertices {step.hinge[0]} "
                             f"and {step.hinge[1]} are at one point; no line through them")
        axis = axis / norm
    else:
        axis = step.axis
        about = start.mean(0) if step.about is None else step.about
    frames = max(step.frames, 1)  # 0 frames: a jump, one frame at the end
    for f in range(1, frames + 1):
        w = f / frames
        t = start if axis is None or step.angle == 0.0 else \
            (start - about) @ axis_angle(axis, w * step.angle).T + about
        t = t + w * step.translate
        for v, target in zip(vs, t, strict=True):
            sim.set_target(int(v), target)
        sim.step(step.iterations)
        run.frame_done(sim)


# ---------------------------------------------------------------------------- pieces

#: side in pixels of one tile of a per-piece texture atlas
ATLAS_TILE = 512
#: front colour of a tile with no image (render.offscreen.FRONT_COLOUR, as 8-bit RGB)
ATLAS_PLAIN = (252, 247, 237)


def parse_pieces(spec, ctx, path: str = "pieces"):
    """The scene's ``pieces`` section: each listed piece moved rigidly (rotate about a
    point, then translate) from the flat pattern, and its own texture.

    Returns (positions (N, 3) or None when nothing moved, pattern): the pattern with a
    texture atlas and remapped uv where a piece names a texture (else unchanged)."""
    from paperpbd.core.geometry import axis_angle

    c, sheet, pattern = ctx.check, ctx.sheet, ctx.pattern
    x = sheet.flat_positions()
    textures: dict[int, Path] = {}
    seen: dict[int, str] = {}
    for i, item in enumerate(c.list(spec, path)):
        p = f"{path}[{i}]"
        c.keys(item, p, required=("piece",), optional=("translate", "rotate", "texture"))
        ref = item["piece"]
        if isinstance(ref, dict):
            piece = int(sheet.piece[ctx.vertex(ref, f"{p}.piece")])
        elif isinstance(ref, int) and not isinstance(ref, bool) and 0 <= ref < sheet.n_pieces:
            piece = int(ref)
        else:
            c.fail(f"{p}.piece", f"expected a piece 0..{sheet.n_pieces - 1} (`paperpbd info` "
                   f"lists them) or {{\"near\": [x, y]}}, got {json.dumps(ref)}")
        if piece in seen:
            c.fail(f"{p}.piece", f"piece {piece} is placed already at {seen[piece]}")
        seen[piece] = p
        verts = np.flatnonzero(sheet.piece == piece)
        if "rotate" in item:
            q = f"{p}.rotate"
            rot = c.keys(item["rotate"], q, required=("axis", "angle"), optional=("about",))
            axis = c.vector(rot["axis"], f"{q}.axis")
            if not np.linalg.norm(axis) > 0:
                c.fail(f"{q}.axis", "the axis direction is zero")
            angle = math.radians(c.number(rot["angle"], f"{q}.angle", -360.0, 360.0))
            # default pivot: the piece's centre in the pattern plane
            about = c.vector(rot["about"], f"{q}.about") if "about" in rot else \
                np.r_[0.5 * (sheet.rest[verts].min(0) + sheet.rest[verts].max(0)), 0.0]
            if angle != 0.0:
                r = axis_angle(axis / np.linalg.norm(axis), angle)
                x[verts] = (x[verts] - about) @ r.T + about
        if "translate" in item:
            x[verts] += c.vector(item["translate"], f"{p}.translate")
        if "texture" in item:
            from paperpbd.pattern.io import check_texture

            tex = ctx.scene_dir / c.string(item["texture"], f"{p}.texture")
            try:
                check_texture(tex, f"{p}.texture")
            except PaperpbdError as exc:
                c.fail("", str(exc))
            textures[piece] = tex
    moved = not np.array_equal(x, sheet.flat_positions())
    if textures:
        pattern = _atlas_pattern(pattern, sheet, textures)
    return (x if moved else None), pattern


def _atlas_pattern(pattern, sheet, textures: dict):
    """The pattern with one atlas image: tile 0 the pattern's own texture (or plain
    paper), then one tile per piece texture, side by side; each textured piece's uv is
    its rest bounding box mapped onto its tile, the others' uv moved into tile 0.
    The renderer draws one texture per mesh, so several become one image here."""
    import dataclasses
    import hashlib
    import tempfile

    from PIL import Image

    from paperpbd.core.files import atomic_write
    from paperpbd.pattern.pattern import normalised_uv

    order = sorted(textures)
    sources = [pattern.texture] + [textures[k] for k in order]
    n = len(sources)
    tile = ATLAS_TILE
    pad = 2.0 / tile  # keep linear filtering inside a tile
    uv = np.asarray(pattern.uv, np.float64).copy()

    def into(k, u):
        out = u.copy()
        out[:, 0] = (k + pad + u[:, 0] * (1 - 2 * pad)) / n
        out[:, 1] = pad + u[:, 1] * (1 - 2 * pad)
        return out

    own = np.isin(sheet.piece, order)
    uv[~own] = into(0, uv[~own])
    for k, piece in enumerate(order, start=1):
        v = np.flatnonzero(sheet.piece == piece)
        uv[v] = into(k, normalised_uv(np.asarray(sheet.rest[v], np.float64)))
    key = hashlib.sha1(repr([(str(s), s.stat().st_mtime_ns, s.stat().st_size)
                             if s is not None else None for s in sources]).encode()).hexdigest()
    out = Path(tempfile.gettempdir()) / "paperpbd-atlas" / f"{key[:16]}.png"
    if not out.exists():
        atlas = Image.new("RGB", (tile * n, tile), ATLAS_PLAIN)
        for k, s in enumerate(sources):
            if s is not None:
                with Image.open(s) as im:
                    atlas.paste(im.convert("RGB").resize((tile, tile)), (k * tile, 0))
        atomic_write(out, lambda tmp: atlas.save(tmp, format="PNG"))
    return dataclasses.replace(pattern, uv=uv, texture=out)

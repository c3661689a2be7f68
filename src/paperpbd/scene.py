"""Scene files: a JSON description of a pattern, a material, a solver and steps.

``load_scene`` validates the whole file (structure, types, vertex references,
grab/release order) before anything runs and returns a ``Scene``;
``run_scene`` plays it on a Simulator.  Every error names the file and the key
path at fault, e.g. ``scene.json: steps[2].drag.frames: expected an integer >= 0``.

Step kinds live in ``STEP_KINDS``: a parser (JSON -> step object, with vertex
references resolved) and a runner (step object, Simulator -> None).  The format
is documented in docs/scenes.md.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from paperpbd.errors import PaperpbdError, SceneError, SolverError
from paperpbd.pattern import GENERATORS, Pattern, load_pattern
from paperpbd.pattern.io import check_texture
from paperpbd.pattern.pattern import NEAR_LIMIT
from paperpbd.scene_assembly import (
    parse_fold,
    parse_glue,
    parse_grab_set,
    parse_move,
    parse_pieces,
    run_fold,
    run_glue,
    run_move,
    scene_constraints,
)
from paperpbd.scene_shaping import (
    parse_drag_shape,
    parse_shape_step,
    run_shape_step,
    run_shaped_drag,
)
from paperpbd.scene_view import parse_view
from paperpbd.sheet import SheetModel
from paperpbd.simulator import BUCKLE_STARTS, Simulator
from paperpbd.solvers import METHOD_NAMES

# ---------------------------------------------------------------------------- checking



#: a drag target farther than this many sheet sizes is an error (a target at 1e300
#: overflowed the solver)
FAR_TARGET = 1e4

#: the largest count (frames, iterations, rings) a scene may ask for
MAX_COUNT = 1_000_000

class Checker:
    """Type checks that raise SceneError naming the file and key path."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, path: str, msg: str):
        raise SceneError(f"{self.source}: {path}: {msg}" if path else f"{self.source}: {msg}")

    def keys(self, obj: Any, path: str, required: tuple = (), optional: tuple = ()) -> dict:
        if not isinstance(obj, dict):
            self.fail(path, f"expected an object, got {type(obj).__name__}")
        allowed = set(required) | set(optional)
        for k in obj:
            if k not in allowed:
                self.fail(path, f"unknown key '{k}' (valid keys: {', '.join(sorted(allowed))})")
        for k in required:
            if k not in obj:
                self.fail(path, f"missing key '{k}'")
        return obj

    def number(self, v: Any, path: str, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.fail(path, f"expected a finite number, got {json.dumps(v)}")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            self.fail(path, f"must be {'>' if lo_open else '>='} {lo}, got {v}")
        if hi is not None and v > hi:
            self.fail(path, f"must be <= {hi}, got {v}")
        return float(v)

    def integer(self, v: Any, path: str, lo: int = 0, hi: int | None = None) -> int:
        """An integer in lo..hi (hi: MAX_COUNT, a count no scene needs: a drag of 1e12
        frames ran on for ever)."""
        hi = MAX_COUNT if hi is None else hi
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(path, f"expected an integer >= {lo}, got {json.dumps(v)}")
        if v < lo:
            self.fail(path, f"expected an integer >= {lo}, got {v}")
        if v > hi:
            self.fail(path, f"expected an integer <= {hi:,}, got {v:,}")
        return int(v)

    def string(self, v: Any, path: str, choices=None) -> str:
        if not isinstance(v, str):
            self.fail(path, f"expected a string, got {json.dumps(v)}")
        if choices is not None and v not in choices:
            self.fail(path, f"'{v}' is not one of {', '.join(choices)}")
        return v

    def vector(self, v: Any, path: str, n: int = 3) -> np.ndarray:
        if not isinstance(v, list) or len(v) != n:
            self.fail(path, f"expected a list of {n} numbers, got {json.dumps(v)}")
        return np.array([self.number(c, f"{path}[{i}]") for i, c in enumerate(v)])

    def list(self, v: Any, path: str, min_len: int = 0) -> list:
        if not isinstance(v, list):
            self.fail(path, f"expected a list, got {type(v).__name__}")
        if len(v) < min_len:
            self.fail(path, f"expected at least {min_len} item(s)")
        return v


@dataclass
class Context:
    """What step parsers need: the checker, the pattern, and the grab set so far."""

    check: Checker
    pattern: Pattern
    sheet: SheetModel
    scene_dir: Path
    seams: list = field(default_factory=list)  # seams the glue steps name by their ends
    grabbed: dict[int, str] = field(default_factory=dict)  # vertex -> where it was grabbed
    released: dict[int, str] = field(default_factory=dict)  # vertex -> where it was released

    def vertex(self, ref: Any, path: str) -> int:
        """A vertex given by index or by {"near": [x, y]} (nearest rest vertex)."""
        n = self.pattern.n_vertices
        if isinstance(ref, bool):
            self.check.fail(path, "expected a vertex index or {\"near\": [x, y]}, got a boolean")
        if isinstance(ref, int):
            if not 0 <= ref < n:
                self.check.fail(path, f"vertex {ref} is out of range 0..{n - 1}")
            return int(ref)
        if isinstance(ref, dict):
            self.check.keys(ref, path, required=("near",))
            p = self.check.vector(ref["near"], f"{path}.near", 2)
            v, d = self.pattern.nearest_vertex(p)
            if d > NEAR_LIMIT * self.pattern.size:
                self.check.fail(path, f"no vertex near {p.tolist()}: the nearest (vertex {v} at "
                                f"{self.pattern.rest[v].tolist()}) is {d:.3g} away, more than "
                                f"{NEAR_LIMIT:g} of the sheet size {self.pattern.size:.3g}")
            return v
        self.check.fail(path, f"expected a vertex index or {{\"near\": [x, y]}}, "
                        f"got {json.dumps(ref)}")

    def require_grabbed(self, v: int, path: str) -> None:
        if v not in self.grabbed:
            why = f" (released at {self.released[v]})" if v in self.released else ""
            self.check.fail(path, f"vertex {v} is not grabbed{why}; grab it first")


# ---------------------------------------------------------------------------- steps


@dataclass
class Grab:
    vertices: list[int]


@dataclass
class Drag:
    vertex: int
    to: np.ndarray
    frames: int
    iterations: int | None = None
    shape: Any = None  # scene_shaping.DragShape: the sheet is re-shaped every frame


@dataclass
class Release:
    vertices: list[int] | None  # None = all


@dataclass
class Solve:
    tolerance: float
    max_iterations: int


def _parse_grab(spec, ctx: Context, path: str) -> Grab:
    if isinstance(spec, dict):
        vs = parse_grab_set(spec, ctx, path)
    else:
        refs = ctx.check.list(spec, path, min_len=1)
        vs = [ctx.vertex(r, f"{path}[{i}]") for i, r in enumerate(refs)]
    for v in vs:
        ctx.grabbed[v] = path
        ctx.released.pop(v, None)
    return Grab(vs)


def _parse_drag(spec, ctx: Context, path: str) -> Drag:
    c = ctx.check
    c.keys(spec, path, required=("vertex", "to", "frames"), optional=("iterations", "shape"))
    v = ctx.vertex(spec["vertex"], f"{path}.vertex")
    ctx.require_grabbed(v, f"{path}.vertex")
    it = spec.get("iterations")
    to = c.vector(spec["to"], f"{path}.to")
    far = FAR_TARGET * max(ctx.pattern.size, 1e-300)
    if np.abs(to[:2] - ctx.pattern.rest.mean(0)).max(initial=0.0) > far or abs(to[2]) > far:
        c.fail(f"{path}.to", f"{to.tolist()} is more than {FAR_TARGET:g} sheet sizes away "
               f"(the sheet is {ctx.pattern.size:.3g} across)")
    return Drag(v, to, c.integer(spec["frames"], f"{path}.frames"),
                None if it is None else c.integer(it, f"{path}.iterations", 1),
                parse_drag_shape(spec, ctx, path, v))


def _parse_release(spec, ctx: Context, path: str) -> Release:
    if spec == "all":
        for v in list(ctx.grabbed):
            ctx.released[v] = path
        ctx.grabbed.clear()
        return Release(None)
    refs = ctx.check.list(spec, path, min_len=1)
    vs = [ctx.vertex(r, f"{path}[{i}]") for i, r in enumerate(refs)]
    for v in vs:
        ctx.require_grabbed(v, path)
        ctx.grabbed.pop(v)
        ctx.released[v] = path
    return Release(vs)


def _parse_solve(spec, ctx: Context, path: str) -> Solve:
    c = ctx.check
    c.keys(spec, path, optional=("tolerance", "max_iterations"))
    return Solve(c.number(spec.get("tolerance", 1e-6), f"{path}.tolerance", 0, lo_open=True),
                 c.integer(spec.get("max_iterations", 10_000), f"{path}.max_iterations", 1))


def _run_grab(step: Grab, sim: Simulator, run: SceneRun) -> None:
    sim.grab(step.vertices)


def _run_drag(step: Drag, sim: Simulator, run: SceneRun) -> None:
    if step.shape is not None:
        return run_shaped_drag(step, sim, run)
    if step.frames == 0:  # a 0-frame drag is a jump: one frame at the target
        sim.set_target(step.vertex, step.to)
        sim.step(step.iterations)
        run.frame_done(sim)
        return
    sim.drag(step.vertex, step.to, step.frames, step.iterations,
             on_frame=lambda f: run.frame_done(sim))


def _run_release(step: Release, sim: Simulator, run: SceneRun) -> None:
    sim.release(step.vertices)


def _run_solve(step: Solve, sim: Simulator, run: SceneRun) -> None:
    done = sim.solve(step.tolerance, step.max_iterations)
    strain, residual = sim.max_strain(), sim.residual()
    record = {"tolerance": step.tolerance, "iterations": done, "max_strain": strain,
              "residual": residual, "converged": bool(residual < step.tolerance),
              "relaid_vertices": sim.relaid}
    if not record["converged"]:
        infeasible = sim.infeasible_grabs()
        record["taut_grabs"] = infeasible.tolist()
        record["reason"] = (
            f"the grabbed vertices {infeasible[:5].tolist()} are asked to be farther apart "
            "than the paper between them allows" if infeasible.size else
            f"the iteration cap ({step.max_iterations}) was reached"
            + ("" if (cause := _row_cause(sim, strain)) is None else f"; {cause}")
            if done >= step.max_iterations else
            f"the solver stopped making progress after {done} iterations at residual "
            f"{residual:.1e}: " + (_row_cause(sim, strain) or _GENERIC_CAUSE))
        if strain >= VISIBLE_STRETCH:
            record["reason"] += _stretch_note(sim)
    run.solves.append(record)
    run.frame_done(sim)


#: a solve that ends with an edge stretched this much (1%) says so and where: paper
#: tears or crumples long before, so the model on screen is not what the pattern gives
#: (hypar.svg with flat faces folded to 0.9: 258%, told only "the model's equilibrium is
#: not within the tolerance here")
VISIBLE_STRETCH = 1e-2


def _stretch_note(sim: Simulator) -> str:
    """'; the paper is stretched by up to ...' (or squeezed, where the worst edge is
    shorter than drawn): the worst edge's place on the pattern and how many edges are
    off their length by VISIBLE_STRETCH or more."""
    from paperpbd.core.geometry import edge_lengths

    sheet = sim.sheet
    change = edge_lengths(sim.positions, sheet.edges) / sheet.edge_rest_length - 1.0
    k = int(np.nanargmax(np.abs(change)))
    at = ", ".join(f"{v:.6g}" for v in sheet.rest[sheet.edges[k]].mean(axis=0))
    over = int((np.abs(change) >= VISIBLE_STRETCH).sum())
    how = "stretched" if change[k] > 0 else "squeezed"
    return (f"; the paper is {how} by up to {100 * abs(change[k]):.3g}% ({over} "
            f"edge{'s' if over != 1 else ''} off by {100 * VISIBLE_STRETCH:g}% or more), the "
            f"most near {{\"near\": [{at}]}}: real paper would tear or crumple there")


def _row_cause(sim: Simulator, strain: float) -> str | None:
    """What keeps a solve from its tolerance where the largest part of its residual is a
    crease held off its angle or a seam held open (None where it is the stretch)."""
    from paperpbd import metrics

    x, rest = sim.positions, sim.sheet.rest
    theta, target, err = metrics.crease_errors(sim.model, sim.control, x)
    gaps = metrics.seam_gaps(sim.model, sim.control, x) / np.mean(sim.sheet.edge_rest_length)
    worst_gap = float(np.nanmax(gaps)) if np.isfinite(gaps).any() else 0.0
    if err.size and err.max() > max(strain, worst_gap):
        k = int(np.argmax(err))
        kind = sim.model.row("crease")
        i, j = kind.verts[k, :2]
        at = ", ".join(f"{v:.6g}" for v in (rest[i] + rest[j]) / 2)
        # faces held flat are hard rows: there the folds give up angle, elsewhere the
        # faces bend
        held = bool(np.isinf(kind.weight).any())
        then = ("some creases give up their angle" if held else
                "the faces bend instead (hold them flat: the pattern option flat_faces)")
        return (f"the creases did not all reach their fold angles: the crease at "
                f"{{\"near\": [{at}]}} is at {np.degrees(theta[k]):.3g} degrees, its target "
                f"{np.degrees(target[k]):.3g} (where no folded state has every crease at "
                f"its angle at once, {then}: fold the lines in turn, or give each the angle "
                "a folded state takes)")
    if worst_gap > strain:
        k = int(np.nanargmax(gaps))
        v = sim.model.row("glue").verts[k, 0]
        at = ", ".join(f"{c:.6g}" for c in rest[v])
        return (f"the seams did not all close: the glued point at {{\"near\": [{at}]}} "
                f"is {worst_gap:.3g} mean edges from its partner (seams that fight each "
                "other, or the folds, or the grabs)")
    return None


_GENERIC_CAUSE = ("the model's equilibrium is not within the tolerance here (constraints "
                  "that fight, a bending weight against the stretch penalty, or a "
                  "triangulation with no straight lines of edges to bend along)")


@dataclass
class StepKind:
    parse: Callable[[Any, Context, str], Any]
    run: Callable[[Any, Simulator, SceneRun], None]


#: every step a scene may hold, in one table (the shaping steps are scene_shaping's)
STEP_KINDS: dict[str, StepKind] = {
    "grab": StepKind(_parse_grab, _run_grab),
    "drag": StepKind(_parse_drag, _run_drag),
    "release": StepKind(_parse_release, _run_release),
    "solve": StepKind(_parse_solve, _run_solve),
    "cylinder": StepKind(parse_shape_step("cylinder"), run_shape_step),
    "cone": StepKind(parse_shape_step("cone"), run_shape_step),
    "fold": StepKind(parse_fold, run_fold),
    "glue": StepKind(parse_glue, run_glue),
    "move": StepKind(parse_move, run_move),
}


# ---------------------------------------------------------------------------- scene


@dataclass
class Scene:
    """A validated scene, ready to run."""

    source: Path
    pattern: Pattern
    sheet: SheetModel
    method: str
    iterations: int | None  # None: the Simulator's default
    tolerance: float | None
    bend_stiffness: float
    steps: list[tuple[str, Any]]
    raw: dict
    extras: dict = field(default_factory=dict)  # validated optional sections (e.g. "view")
    constraints: tuple = ()  # row kinds: the pattern's creases, the glue of every seam
    positions: np.ndarray | None = None  # (N, 3) start ("pieces" placed); None: flat
    buckle: str = "arch"  # Simulator(buckle=...)

    def simulator(self) -> Simulator:
        sim = Simulator(self.sheet, method=self.method, bend_stiffness=self.bend_stiffness,
                        iterations=self.iterations, tolerance=self.tolerance,
                        constraints=self.constraints, positions=self.positions,
                        buckle=self.buckle)
        # a piece the "pieces" section placed is the flat pattern moved rigidly: nothing
        # acts on it yet, so it stays there bit for bit until a step does
        sim.touched[:] = False
        return sim


#: top-level sections beyond the core ones: name -> validator(value, checker, path) -> value
EXTRA_SECTIONS: dict[str, Callable[[Any, Checker, str], Any]] = {
    "view": parse_view,  # camera, window size, strain map: scene_view.View (no pyvista)
}

TOP_KEYS = ("pattern", "texture", "material", "solver", "steps", "description", "pieces")


def load_scene(path: str | Path) -> Scene:
    path = Path(path)
    if not path.exists():
        raise SceneError(f"{path}: no such scene file")
    try:
        raw = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise SceneError(f"{path}:{exc.lineno}:{exc.colno}: invalid JSON ({exc.msg})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read scene ({exc})") from None
    return parse_scene(raw, source=str(path), scene_dir=path.parent)


def parse_scene(raw: Any, source: str = "<scene>", scene_dir: Path | str = ".") -> Scene:
    c = Checker(source)
    scene_dir = Path(scene_dir)
    c.keys(raw, "", required=("pattern", "steps"),
           optional=TOP_KEYS + tuple(EXTRA_SECTIONS))
    texture = raw.get("texture")
    if texture is not None:
        texture = scene_dir / c.string(texture, "texture")
    pattern = _load_pattern(raw["pattern"], c, scene_dir, texture)

    mat = c.keys(raw.get("material", {}), "material",
                 optional=("bend_stiffness", "bending", "paper", "length_unit",
                           "isometric_stiffness"))
    bend = c.number(mat.get("bend_stiffness", 0.05), "material.bend_stiffness", 0)
    bending = c.string(mat.get("bending", "links"), "material.bending", BENDING_MODELS)
    sol = c.keys(raw.get("solver", {}), "solver",
                 optional=("method", "iterations", "tolerance", "buckle"))
    method = c.string(sol.get("method", "auto"), "solver.method", list(METHOD_NAMES))
    # None: the Simulator's default, its solver's frame_budget (method and size)
    iterations = None if sol.get("iterations") is None else \
        c.integer(sol["iterations"], "solver.iterations", 1)
    tolerance = None if sol.get("tolerance") is None else \
        c.number(sol["tolerance"], "solver.tolerance", 0)
    buckle = c.string(sol.get("buckle", "arch"), "solver.buckle", list(BUCKLE_STARTS))
    if "description" in raw:
        c.string(raw["description"], "description")

    sheet = SheetModel(pattern)
    ctx = Context(c, pattern, sheet, scene_dir)
    positions = None
    if "pieces" in raw:  # pieces moved rigidly from the flat pattern, their own textures
        positions, pattern = parse_pieces(raw["pieces"], ctx, "pieces")
    steps = []
    for i, step in enumerate(c.list(raw["steps"], "steps")):
        p = f"steps[{i}]"
        if not isinstance(step, dict) or len(step) != 1:
            c.fail(p, f"a step is an object with exactly one key (one of "
                   f"{', '.join(STEP_KINDS)}), got {json.dumps(step)[:80]}")
        (kind, spec), = step.items()
        if kind not in STEP_KINDS:
            c.fail(p, f"unknown step '{kind}' (valid steps: {', '.join(STEP_KINDS)})")
        steps.append((kind, STEP_KINDS[kind].parse(spec, ctx, f"{p}.{kind}")))
    extras = {k: EXTRA_SECTIONS[k](raw[k], c, k) for k in EXTRA_SECTIONS if k in raw}
    try:
        constraints = scene_constraints(pattern, sheet, ctx.seams)
    except PaperpbdError as exc:
        c.fail("pattern", str(exc))
    bend, extra = _material(mat, bend, bending, c, pattern, sheet)
    constraints = constraints + extra
    return Scene(Path(source), pattern, sheet, method, iterations, tolerance, bend, steps, raw,
                 extras, constraints, positions, buckle)


#: the bending energies a scene may choose: the paper's compression-only bend links
#: (its eq. 3, weight ``bend_stiffness``), or the isometric quadratic energy of Bergou
#: et al. 2006 (constraints/isometric.py) in their place
BENDING_MODELS = ("links", "isometric")

#: metres per unit of a pattern's coordinates, for the material presets
UNIT_METRES = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "in": 0.0254, "pt": 0.0254 / 72,
               "px": 0.0254 / 96}


def _material(mat: dict, bend: float, bending: str, c: Checker, pattern, sheet):
    """(bend_stiffness, extra row kinds) of the material section: a paper preset
    (``paperpbd.material``) sets the stiffness of the chosen bending energy from its
    thickness and modulus; ``isometric`` replaces the bend links."""
    from paperpbd.constraints.isometric import isometric_bending
    from paperpbd.material import PRESETS

    paper = None
    if "paper" in mat:
        paper = PRESETS[c.string(mat["paper"], "material.paper", list(PRESETS))]
        if "length_unit" in mat:
            unit = c.number(mat["length_unit"], "material.length_unit", 0, lo_open=True)
        elif pattern.units in UNIT_METRES:
            unit = UNIT_METRES[pattern.units]
        else:
            c.fail("material.length_unit", f"the pattern gives no units ('{pattern.units}'): "
                   "say how many metres one unit of its coordinates is, e.g. 0.001")
        if "bend_stiffness" in mat or "isometric_stiffness" in mat:
            c.fail("material", "give either 'paper' or a stiffness, not both")
    if bending == "links":
        if paper is not None:  # matched to the plate at a bend radius of a quarter sheet
            bend = paper.bend_stiffness(unit, 0.25 * pattern.size, sheet)
        return bend, ()
    if paper is not None:
        w = paper.isometric_stiffness(unit, sheet)
    else:
        w = c.number(mat.get("isometric_stiffness", 1.0), "material.isometric_stiffness", 0)
    return 0.0, (isometric_bending(sheet, w),)


def _load_pattern(spec: Any, c: Checker, scene_dir: Path, texture: Path | None) -> Pattern:
    try:
        if isinstance(spec, str):
            return load_pattern(scene_dir / spec, texture=texture)
        if isinstance(spec, dict) and "file" in spec:
            # a drawn pattern with reader options: {"file": "net.svg", "spacing": 2.0, ...}
            name = c.string(spec["file"], "pattern.file")
            options = {k: v for k, v in spec.items() if k != "file"}
            return load_pattern(scene_dir / name, texture=texture, **options)
        if isinstance(spec, dict) and "generator" in spec:
            name = c.string(spec["generator"], "pattern.generator", sorted(GENERATORS))
            params = {k: v for k, v in spec.items() if k != "generator"}
            import inspect

            allowed = tuple(inspect.signature(GENERATORS[name]).parameters)
            c.keys(params, "pattern", optional=allowed)
            pattern = GENERATORS[name](**params)
            if texture is not None:
                check_texture(texture, "texture")
                pattern = Pattern(pattern.rest, pattern.triangles, pattern.uv, texture,
                                  pattern.source)
            return pattern
    except SceneError:
        raise
    except PaperpbdError as exc:
        c.fail("pattern", str(exc))
    except TypeError as exc:
        c.fail("pattern", f"bad generator parameters ({exc})")
    c.fail("pattern", "expected a file name, {\"file\": NAME, ...options} or "
           "{\"generator\": NAME, ...parameters}")


# ---------------------------------------------------------------------------- running


@dataclass
class SceneRun:
    """The outcome of playing a scene: the simulator and what was measured on the way."""

    scene: Scene
    sim: Simulator
    on_frame: Callable[[Simulator], None] | None = None
    frame_max_strain: list[float] = field(default_factory=list)
    solves: list[dict] = field(default_factory=list)
    wall_time: float = 0.0

    def frame_done(self, sim: Simulator) -> None:
        self.frame_max_strain.append(sim.max_strain())
        if self.on_frame is not None:
            self.on_frame(sim)

    def metrics(self) -> dict:
        from paperpbd import metrics

        sim, sheet = self.sim, self.scene.sheet
        out = {"scene": str(self.scene.source), "method": sim.method,
               "vertices": sheet.n_vertices, "triangles": int(sheet.triangles.shape[0]),
               "edges": sheet.n_edges, "bend_edges": int(sheet.bend_edges.shape[0]),
               **metrics.strain_summary(sheet, sim.positions),
               "max_residual": metrics.grab_residual(sim.positions, sim.control.grabbed,
                                                     sim.control.targets),
               # grabbed vertices held short of their targets: the paper between them
               # is taut (what the residual above is, when it is not the solver's)
               "taut_grabs": sim.infeasible_grabs().tolist(),
               "iterations": sim.total_iterations, "frames": sim.frames,
               # the frame budget in use (the Simulator's default depends on the method)
               "frame_iterations": sim.iterations, "frame_tolerance": sim.tolerance,
               "max_frame_strain": max(self.frame_max_strain, default=0.0),
               "frames_relaid": sim.solver.frames_relaid,
               "wall_time": self.wall_time, "solves": self.solves,
               "shapings": getattr(self, "shapings", []),
               **metrics.assembly_summary(sim.model, sim.control, sim.positions)}
        return out


def run_scene(scene: Scene, on_frame: Callable[[Simulator], None] | None = None,
              on_step: Callable[[int, str, Simulator], None] | None = None) -> SceneRun:
    """Play every step; ``on_frame`` is called after each simulated frame."""
    sim = scene.simulator()
    run = SceneRun(scene, sim, on_frame)
    t0 = time.perf_counter()
    for i, (kind, step) in enumerate(scene.steps):
        try:
            STEP_KINDS[kind].run(step, sim, run)
        except SceneError:
            raise  # says its file and key already
        except PaperpbdError as exc:  # a solver's or shaping's: name the scene and step
            msg = str(exc).removeprefix(f"{kind}: ")
            error = SolverError if isinstance(exc, SolverError) else SceneError
            raise error(f"{scene.source}: steps[{i}].{kind}: {msg}") from None
        if on_step is not None:
            on_step(i, kind, sim)
    run.wall_time = time.perf_counter() - t0
    return run


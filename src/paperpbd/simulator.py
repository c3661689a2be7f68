"""Simulator: a model, its State, its Control and a solver, driven by grabs and drags."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from paperpbd.constraints.base import RowConstraints
from paperpbd.constraints.links import max_strain
from paperpbd.core.geometry import rigid_align
from paperpbd.errors import SolverError
from paperpbd.model import Model
from paperpbd.sheet import SheetModel
from paperpbd.solvers import kernels, make_solver
from paperpbd.solvers.base import residual
from paperpbd.solvers.relay import RINGS, relay_patch
from paperpbd.state import Control, State

#: relative height of the bump a perfectly flat sheet gets before its first solve, so
#: that compression buckles it; the bump is towards +z, the printed side
FLAT_BUCKLE_BUMP = 1e-4
#: Simulator(buckle=...): how a flat sheet starts to buckle
BUCKLE_STARTS = ("arch", "bump")
#: the Euler arch a flat sheet gets for a shortening (``Simulator._euler_arch``) is that of
#: at most this shortening: beyond, a sine is no elastica (its height would exceed the chord)
ARCH_MAX_SHORTENING = 0.5

#: a grabbed point that jumps farther than this fraction of the sheet size in one frame
#: carries its piece rigidly first (the solver then only has to bend it, not drag it)
JUMP_FRACTION = 0.25
#: grabbed moves shorter than this many mean edge lengths per frame get no warm start
JUMP_EDGES = 0.5
#: the warm start spreads grabbed moves from at most this many of the grabbed points
SPREAD_SOURCES = 48
#: a solve lays a crumpled patch again at most this many times (``_relay_stalls``)
RELAY_TRIES = 3


class Simulator:
    """Advance a sheet under grabbed-vertex targets.

    Args:
        sheet: the static sheet model.
        constraints: row constraint kinds beyond stretch and bend (creases, glue).
        method: solver name: ``auto`` (newton on small sheets, hybrid on large ones;
            solvers.resolve_method), ``gs``, ``hybrid`` or ``newton``.
        bend_stiffness: weight k of the bend links (energy 0.5 k C^2; stretch is hard).
        iterations: per-frame iteration budget of ``step`` (None: the solver's
            ``frame_budget``, which depends on the method and the sheet).
        tolerance: a frame stops early once max edge strain is below this (0: never;
            None: the solver's ``frame_budget``).
        buckle: how a sheet exactly flat at a frame's start buckles when its grabs are
            pulled together: ``arch`` gives it the Euler arch of the shortening
            (``_euler_arch``), ``bump`` only the tiny bump every flat sheet gets (local
            constraints alone: the paper's Fig. 11).
    """

    def __init__(self, sheet: SheetModel, method: str = "auto", bend_stiffness: float = 0.05,
                 iterations: int | None = None, tolerance: float | None = None,
                 positions=None,
                 constraints: tuple[RowConstraints, ...] = (), buckle: str = "arch"):
        if buckle not in BUCKLE_STARTS:
            raise ValueError(f"buckle must be one of {', '.join(BUCKLE_STARTS)}, got {buckle!r}")
        self.buckle = buckle
        self.sheet = sheet
        self.model = Model(sheet, bend_stiffness, constraints)
        self.solver = make_solver(method, self.model)
        self.control = Control()
        for kind in self.model.rows:  # the sheet starts as cut: flat, nothing glued yet
            if kind.name == "crease":
                self.control.row_target["crease"] = np.zeros(len(kind))
            if kind.name == "glue":
                self.control.row_scale["glue"] = np.zeros(len(kind))
        default_iterations, default_tolerance = self.solver.frame_budget()
        self.iterations = int(default_iterations if iterations is None else iterations)
        self.tolerance = float(default_tolerance if tolerance is None else tolerance)
        x = sheet.flat_positions() if positions is None else np.array(positions, np.float64)
        self.state = State(np.ascontiguousarray(x))
        # pieces something acted on (grab, shaping, fold, glue); the others stay exactly
        # where they are, whatever the solver does to its rounding
        self.touched = np.zeros(sheet.n_pieces, bool)
        self.relaid = 0  # vertices the last solve laid again (_relay_stalls)
        if positions is not None:
            moved = np.flatnonzero((self.state.positions != sheet.flat_positions()).any(axis=1))
            self.touched[sheet.piece[moved]] = True
        self.total_iterations = 0
        self.frames = 0
        # (grabbed vertices, their pairs' rest distances, the paths on the paper between
        # them where found: nan where not yet)
        self._grab_limits = None
        self._rest_paths = None  # a RestPaths of the sheet, made when first needed
        self.solve_time = 0.0

    @property
    def positions(self) -> np.ndarray:
        return self.state.positions

    @property
    def method(self) -> str:
        return self.solver.name

    def grab(self, vertices, targets=None) -> None:
        """Hold vertices (at their current positions, or at ``targets``)."""
        vertices = np.asarray(vertices, dtype=np.int64).ravel()
        self.control.grab(vertices, self.state.positions[vertices] if targets is None
                          else targets)
        self.touched[self.sheet.piece[vertices]] = True

    def release(self, vertices=None) -> None:
        """Let go of some grabbed vertices (all when None)."""
        self.control.release(vertices)

    def set_positions(self, positions) -> None:
        """Replace every vertex position (a shaping's initial state, a loaded mesh):
        positions (N, 3), finite; the solver starts from them on the next step."""
        x = np.asarray(positions, dtype=np.float64)
        n = self.sheet.n_vertices
        if x.shape != (n, 3):
            raise SolverError(f"positions must be {n} x 3, got shape {x.shape}")
        bad = np.flatnonzero(~np.isfinite(x).all(axis=1))
        if bad.size:
            raise SolverError(f"position of vertex {bad[0]} is not finite "
                              f"({x[bad[0]].tolist()}; {bad.size} such vertices)")
        moved = np.flatnonzero((x != self.state.positions).any(axis=1))
        self.touched[self.sheet.piece[moved]] = True
        self.state.positions[:] = x

    def set_row_target(self, kind: str, target) -> None:
        """Per-frame targets (K,) of a row kind (fold angles in radians for "crease")."""
        rows = self._row_kind(kind)
        t = np.asarray(target, dtype=np.float64)
        if t.shape != (len(rows),) or not np.isfinite(t).all():
            raise SolverError(f"{kind} targets must be {len(rows)} finite numbers")
        changed = t != self.control.row_target.get(kind, rows.target)
        self.touched[self.sheet.piece[rows.verts[changed].ravel()]] = True
        self.control.row_target[kind] = t.copy()

    def set_row_scale(self, kind: str, scale) -> None:
        """Weight scale (K,) of each constraint of a row kind: 0 = off, 1 = on (a seam
        zips by switching its rows on in order)."""
        rows = self._row_kind(kind)
        s = np.asarray(scale, dtype=np.float64)
        if s.shape != (len(rows),) or not ((s >= 0) & np.isfinite(s)).all():
            raise SolverError(f"{kind} scales must be {len(rows)} finite numbers >= 0")
        self.touched[self.sheet.piece[rows.verts[s > 0].ravel()]] = True
        self.control.set_row_scale(kind, s)

    def _row_kind(self, kind: str):
        rows = self.model.row(kind)
        if rows is None:
            raise SolverError(f"this sheet has no {kind} constraints")
        return rows

    def set_target(self, vertex: int, target) -> None:
        target = np.asarray(target, dtype=np.float64)
        if target.shape != (3,) or not np.isfinite(target).all():
            raise SolverError(f"target of vertex {vertex} must be 3 finite numbers, "
                              f"got {target.tolist()}")
        self.control.set_target(vertex, target)

    def held_targets(self) -> np.ndarray:
        """(G, 3) where the grabbed vertices are actually held: the requested targets,
        pulled together where two grabs of one piece are asked to be farther apart than
        the shortest path on the paper between them (paper cannot stretch, so it goes
        taut between them).  That path is the straight line at rest, or, where a cut or
        a notch is in its way, the way around it (core/geodesic.py)."""
        from scipy.spatial.distance import pdist, squareform

        g, t = self.control.grabbed, self.control.targets
        if len(g) < 2:
            return t.copy()
        eps = 1e-12 * self.sheet.size
        # the common case, every pair within its rest distance, in one pass over the pairs
        # (the pairs' rest distances kept for the grab set: the 100k edge drag's 318
        # grabbed vertices took 8 ms a frame in (G, G, 3) temporaries, of its 100)
        if self._grab_limits is None or not np.array_equal(self._grab_limits[0], g):
            piece = self.sheet.piece[g].astype(np.float64)[:, None]
            straight = np.where(pdist(piece) == 0, pdist(self.sheet.rest[g]), np.inf)
            self._grab_limits = (g.copy(), straight, np.full(len(straight), np.nan))
        dist = pdist(t)
        over = dist - self._grab_limits[1] > eps
        if not over.any():
            return t.copy()
        limits = self._around(over)
        if not (dist - limits > eps).any():
            return t.copy()
        limit = squareform(limits)
        p = t.copy()
        for _ in range(200):
            d = p[:, None] - p[None]
            dist = np.linalg.norm(d, axis=2)
            excess = np.where(dist > limit, dist - limit, 0.0)
            if excess.max() <= eps:
                break
            # each pair moves both ends halfway towards meeting its limit (Jacobi; averaged)
            with np.errstate(invalid="ignore", divide="ignore"):
                pull = np.where(excess[..., None] > 0, d / dist[..., None] * excess[..., None], 0)
            count = np.maximum((excess > 0).sum(1), 1)
            p -= 0.5 * pull.sum(1) / count[:, None]
        return p

    def _around(self, over: np.ndarray) -> np.ndarray:
        """The grab pairs' limits (condensed, as pdist's): the straight rest distance,
        and for the pairs ``over`` it the shortest path on the paper (found once per
        grab set)."""
        g, straight, around = self._grab_limits
        todo = over & np.isnan(around)
        if todo.any():
            if self._rest_paths is None:
                from paperpbd.core.geodesic import RestPaths

                self._rest_paths = RestPaths(self.sheet.rest, self.sheet.triangles,
                                             self.sheet.piece)
            i, j = np.triu_indices(len(g), 1)
            for k in np.flatnonzero(todo):
                around[k] = self._rest_paths.distance(int(g[i[k]]), int(g[j[k]]))
        return np.where(np.isnan(around), straight, around)

    def infeasible_grabs(self, tolerance: float = 1e-9) -> np.ndarray:
        """Grabbed vertices whose requested target cannot be reached (taut sheet)."""
        held = self.held_targets()
        off = np.linalg.norm(held - self.control.targets, axis=1)
        return self.control.grabbed[off > tolerance * self.sheet.size]

    def step(self, iterations: int | None = None) -> int:
        """One frame: grabbed vertices jump to their targets, the solver relaxes the rest."""
        budget = self.iterations if iterations is None else int(iterations)
        return self._relax(budget, self.tolerance)

    def solve(self, tolerance: float = 1e-6, max_iterations: int = 10_000) -> int:
        """Iterate until max edge strain < tolerance (or max_iterations); returns iterations.
        Where the solver stops short of the tolerance on a crumpled patch (a local
        minimum of the stretch), the patch is laid again smooth and the solve goes on
        (``_relay_stalls``)."""
        return self._relax(int(max_iterations), float(tolerance), relay_stalls=True)

    def drag(self, vertex: int, to, frames: int, iterations: int | None = None,
             on_frame: Callable[[int], None] | None = None) -> None:
        """Move a grabbed vertex's target in a straight line to ``to`` over ``frames`` frames."""
        start = self.control.target_of(vertex).copy()
        to = np.asarray(to, dtype=np.float64)
        for f in range(1, int(frames) + 1):
            self.set_target(vertex, start + (to - start) * (f / frames))
            self.step(iterations)
            if on_frame is not None:
                on_frame(f)

    def _relax(self, budget: int, tolerance: float, relay_stalls: bool = False) -> int:
        t0 = time.perf_counter()
        x = self.state.positions
        before = x.copy()
        held = self.held_targets()
        self._arch_if_flat(x, held)
        start_frame(self.sheet, self.solver, self.state, self.control, held)
        self._bump_if_flat(x)
        self.solver.begin_frame()
        done = self.solver.step(self.state, self.control, budget, tolerance)
        if relay_stalls:
            done += self._relay_stalls(budget - done, tolerance)
        idle = ~self.touched[self.sheet.piece]
        if idle.any():
            x[idle] = before[idle]
        if not np.isfinite(x).all():
            x[:] = before
            raise SolverError(f"solver '{self.method}' produced non-finite positions; "
                              "the previous frame was kept")
        self.total_iterations += done
        self.frames += 1
        self.solve_time += time.perf_counter() - t0
        return done

    def _relay_stalls(self, budget: int, tolerance: float) -> int:
        """After a solve that stopped early above its tolerance with the stretch as the
        cause (no taut grab, no crease or seam held off): up to RELAY_TRIES times, the
        strained patch laid again smooth (solvers/relay.py) and the solve run on with
        what is left of the budget; the least strained state is kept.  Returns the
        iterations run; ``relaid`` is how many vertices the kept state had laid again."""
        x = self.state.positions
        done = self.relaid = 0
        held = np.zeros(self.sheet.n_vertices, bool)
        held[self.control.grabbed] = True
        best, best_strain = x.copy(), self.max_strain()
        for k in range(RELAY_TRIES):
            if not (budget - done > 0 and best_strain >= tolerance
                    and residual(self.solver, x, self.control) <= best_strain) \
                    or self.infeasible_grabs().size:
                break
            moved = relay_patch(self.sheet, x, held, RINGS * 2 ** k)
            if moved == 0:
                break
            self.solver.begin_frame()
            done += self.solver.step(self.state, self.control, budget - done, tolerance)
            if self.max_strain() < best_strain:
                best, best_strain = x.copy(), self.max_strain()
                self.relaid += moved
            else:
                x[:] = best  # no better: a wider patch from the best state
        return done

    def _is_flat(self, x: np.ndarray) -> np.ndarray | None:
        """The free vertices of the pieces something acted on, where the whole sheet is
        exactly flat and not folded (None where it is not, or nothing is free)."""
        free = self.touched[self.sheet.piece].copy()
        free[self.control.grabbed] = False
        if not free.any() or np.ptp(x[:, 2]) > 1e-12 * self.sheet.size:
            return None
        # folded flat (a crease at 180 degrees): its layers face both ways, and a bump or
        # an arch made from the rest layout would push them through each other
        t = self.sheet.triangles
        a, b, c = x[t[:, 0], :2], x[t[:, 1], :2], x[t[:, 2], :2]
        area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        if (area > 0).any() and (area < 0).any():
            return None
        return free

    def _arch_if_flat(self, x: np.ndarray, held: np.ndarray) -> None:
        """With ``buckle`` "arch", each piece of an exactly flat sheet whose grabs this
        frame pulls closer than their rest distance gets the Euler arch of that
        shortening -- before the warm start, which moves a flat sheet."""
        free = self._is_flat(x) if self.buckle == "arch" else None
        if free is None:
            return
        for pc in np.unique(self.sheet.piece[free]):
            self._euler_arch(x, held, free & (self.sheet.piece == pc))

    def _bump_if_flat(self, x: np.ndarray) -> None:
        """A sheet still exactly flat gets a bump FLAT_BUCKLE_BUMP high, so that
        compression buckles it."""
        free = self._is_flat(x)
        if free is None:
            return
        r = self.sheet.rest
        lo, span = r.min(0), np.maximum(np.ptp(r, axis=0), 1e-300)
        u = (r - lo) / span
        bump = np.sin(np.pi * u[:, 0]) * np.sin(np.pi * u[:, 1])
        x[free, 2] += FLAT_BUCKLE_BUMP * self.sheet.size * bump[free]

    def _euler_arch(self, x: np.ndarray, held: np.ndarray, verts: np.ndarray) -> None:
        """z += A sin(pi u) on ``verts`` (one flat piece), u the rest position along its most
        shortened pair of grabs (rest distance D, held d = (1 - c) D), A = (2 d / pi)
        sqrt(c / (1 - c)): the arch of that chord whose length is D.

        A flat sheet's linearised stretch has no out-of-plane stiffness, so from flat (or
        the tiny bump) Gauss-Newton's steps for a shortening kink the sheet next to the
        grab, where the bump's slope gives them leverage, and PD grows a buckle only over
        many steps: bundled paper_loop.json (2991 vertices, its end carried 2 mm in and up
        in its first frame) had frames at strain 5.3e-2, folded 107-175 degrees at 1000
        iterations to 1e-3, and ended in an S of two lobes, energy 6.1e-2.  From the arch
        its frames stay at 1.1e-3 and it ends in the one-lobe pinned elastica, energy
        2.5e-2 (both converged to 1e-6).  Up, towards +z, as the bump.  ``verts``: the
        free vertices of one piece."""
        piece = self.sheet.piece[verts][0]
        g = np.flatnonzero(self.sheet.piece[self.control.grabbed] == piece)
        if len(g) < 2:
            return
        rest = self.sheet.rest[self.control.grabbed[g]]
        rest_d = np.linalg.norm(rest[:, None] - rest[None], axis=2)
        held_d = np.linalg.norm(held[g][:, None] - held[g][None], axis=2)
        with np.errstate(invalid="ignore", divide="ignore"):
            c = np.where(rest_d > 0, 1.0 - held_d / rest_d, 0.0)
        a, b = np.unravel_index(int(np.argmax(c)), c.shape)
        c = float(c[a, b])
        if not c > 0.0:
            return
        c = min(c, ARCH_MAX_SHORTENING)
        height = (2.0 * (1.0 - c) * rest_d[a, b] / np.pi) * np.sqrt(c / (1.0 - c))
        if not height > FLAT_BUCKLE_BUMP * self.sheet.size:
            return  # a push of the rounding's size (pieces placed, grabs not moved): the bump
        axis = (rest[b] - rest[a]) / rest_d[a, b]
        u = np.clip((self.sheet.rest[verts] - rest[a]) @ axis / rest_d[a, b], 0.0, 1.0)
        x[verts, 2] += height * np.sin(np.pi * u)

    def save(self, path) -> None:
        """Save the state (positions, grabs, targets) to an .npz file, atomically."""
        from paperpbd.state import save_state

        save_state(path, self.state, self.control, self.sheet.rest)

    def load(self, path) -> None:
        """Restore a state saved by ``save`` for this sheet."""
        from paperpbd.state import load_state

        state, control = load_state(path, self.sheet.rest)
        self.state.positions[:] = state.positions
        self.control.grabbed, self.control.targets = control.grabbed, control.targets
        self.control.version += 1
        self.touched[:] = True

    def residual(self) -> float:
        """How far the sheet is from satisfying its model: the larger of the max edge
        strain and each crease's angle error (radians) and seam gap (in mean edges);
        what ``solve``'s tolerance applies to."""
        return residual(self.solver, self.state.positions, self.control)

    def max_strain(self) -> float:
        return float(max_strain(self.state.positions, self.sheet.edges,
                                self.sheet.edge_rest_length))



def start_frame(sheet: SheetModel, solver, state: State, control: Control,
                held: np.ndarray) -> None:
    """Warm start of a frame, in place on ``state.positions``: the solver's own
    prediction where it has one, else ``follow_grabbed_moves``; grabbed vertices end at
    ``held`` (G, 3)."""
    x = state.positions
    if not solver.predict(state, control, held):
        follow_grabbed_moves(sheet, x, control.grabbed, held)
    x[control.grabbed] = held


def follow_grabbed_moves(sheet: SheetModel, x: np.ndarray, grabbed: np.ndarray,
                         held: np.ndarray) -> None:
    """Warm start for grabbed points that move more than JUMP_EDGES mean edge lengths in
    a frame, in place on ``x`` (N, 3): the piece follows them rigidly (translation, or
    the best rigid motion for a jump beyond JUMP_FRACTION of the sheet), and what the
    rigid motion leaves of their moves is spread over the piece by inverse-square rest
    distance (Shepard).  Without it, a big move tangles the triangles next to the
    grabbed vertex before the solver runs, and no local or Gauss-Newton step untangles
    that quickly.  ``held``: (G, 3) where the ``grabbed`` (G,) vertices go this frame."""
    g = grabbed
    if len(g) == 0:
        return
    move = held - x[g]
    piece = sheet.piece
    h = JUMP_EDGES * float(np.mean(sheet.edge_rest_length))
    for pc in np.unique(piece[g]):
        sel = piece[g] == pc
        m = move[sel]
        if not np.linalg.norm(m, axis=1).max() > h:
            continue
        verts = np.flatnonzero(piece == pc)
        if np.abs(m - m[0]).max() <= 1e-12 * sheet.size:
            x[verts] += m[0]
            continue
        if np.linalg.norm(m, axis=1).max() > JUMP_FRACTION * sheet.size:
            x[verts] = rigid_align(x[g[sel]], held[sel], x[verts])
        left = held[sel] - x[g[sel]]
        src = _spread_sources(sheet.rest[g[sel]], left)
        left = np.ascontiguousarray(left[src])
        kernels.shepard_spread(x, verts, sheet.rest,
                               np.ascontiguousarray(sheet.rest[g[sel]][src]), left,
                               (0.5 * h) ** 2)


def _spread_sources(points: np.ndarray, moves: np.ndarray) -> np.ndarray:
    """Indices of at most SPREAD_SOURCES of the grabbed ``points`` (G, 2) with their
    ``moves`` (G, 3): farthest-point sampling in (rest position, move) space, from the
    largest move, so that points spread over the sheet and every distinct move are
    kept (one point dragged among a hundred held ones is always a source).  The
    Shepard spread costs N x sources, and a long grabbed edge (318 vertices at 100k)
    carries no more shape than a few dozen of its points; the grabbed vertices
    themselves are set exactly afterwards."""
    g = len(points)
    if g <= SPREAD_SOURCES:
        return np.arange(g)
    feat = np.column_stack([points, moves])
    first = int(np.argmax((moves ** 2).sum(1)))
    chosen = [first]
    d2 = ((feat - feat[first]) ** 2).sum(1)
    for _ in range(SPREAD_SOURCES - 1):
        k = int(np.argmax(d2))
        chosen.append(k)
        d2 = np.minimum(d2, ((feat - feat[k]) ** 2).sum(1))
    return np.sort(np.array(chosen))

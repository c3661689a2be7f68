"""hybrid: a projective-dynamics phase, then Gauss-Newton -- a composition of the two.

A frame starts with Anderson-accelerated PD steps (solvers/pd.py), which remove the
global error cheaply but converge only linearly and weight bending differently from
the paper's energy.  Once the strain is below SWITCH_STRAIN or PD stops making
progress, the frame continues with the ``newton`` solver's Gauss-Newton iterations
(same energy and safeguard as ``newton``), which converge fast from a nearly
isometric start -- on sheets of at most GN_MAX_VERTICES vertices.  On larger sheets,
where a factorisation of the whole sheet costs too much for a frame, a stalled PD
phase hands over to Gauss-Newton on a patch about the strained edges when the error
is local and the sheet's bending resists a fold (the isometric energy), and a long
call (a ``solve``) to Gauss-Newton on the whole sheet when it is not -- for as long as
Gauss-Newton makes faster progress per second of work than PD did (a buckling, crumpling
sheet: it does not).  Without either, PD runs the frame to its budget.  Next to
point grabs on the paper's bend links a frame's PD is judged stalled only after PD_MAX
steps: there Gauss-Newton, on a patch or the whole sheet, folds the sheet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix

from paperpbd.constraints.links import max_strain
from paperpbd.core.geometry import edge_strain
from paperpbd.model import Model
from paperpbd.solvers.base import Solver, residual
from paperpbd.solvers.newton import GaussNewtonSolver
from paperpbd.solvers.pd import (
    PD_FRAME_ITERATIONS,
    PD_FRAME_TOLERANCE,
    ProjectiveDynamics,
    is_solve,
)
from paperpbd.solvers.relay import relay_patch
from paperpbd.state import Control, State

#: the frame goes over to Gauss-Newton below this max strain
SWITCH_STRAIN = 1e-4
#: ... or when PD_CHECK PD steps reduce the best max strain by less than this factor
STALL_RATIO = 0.97
PD_CHECK = 20
#: at most this many PD steps per frame before Gauss-Newton takes over.  A frame of a
#: sheet above GN_MAX_VERTICES with point grabs and the paper's bend links (not a solve
#: to below SWITCH_STRAIN) is not judged stalled before: where PD stalls there,
#: whole-sheet Gauss-Newton folds the sheet next to the grab as a patch did (PATCH_RINGS;
#: 47 degrees at 1.7 edges from it by the 20th frame).  The 10k point drag (bench
#: meshes.py: 1000 iterations to 1e-3 a frame, 120 frames, meshes of seeds 20261215, 0,
#: 1, 2), Gauss-Newton on a stall against PD to PD_MAX: median frame 17.1-18.3 against
#: 18.0-25.2 ms, slowest 1.47-1.68 against 0.70-0.80 s, all frames 7.9-8.3 against
#: 3.5-5.2 s, worst angle between faces 62-81 against 39-45 degrees.  With whole edges
#: held (its jittered edge drag) Gauss-Newton on a stall stays: there PD sits near the
#: tolerance for good (to PD_MAX: median 23-35 against 11-13 ms)
PD_MAX = 400
#: on sheets where Gauss-Newton runs, a frame whose mean edge strain starts below
#: GN_FIRST_MEAN_STRAIN skips the PD phase: a small, local error (a grabbed vertex
#: moved a little) is removed in a few Gauss-Newton steps, while PD would spend the
#: frame's budget before handing over (assets/scenes/strip_drag.json, 451 vertices:
#: worst frame 9.2e-5 against 1.5e-1 with PD first).  The same on larger sheets in a
#: solve to a tolerance below SWITCH_STRAIN, which only Gauss-Newton reaches (shaped
#: Delaunay cones to 1e-6, bench/shape.py: 1271 vertices 1.9 s -> 0.68 s, 9884
#: vertices 48.7 s -> 11.3 s); not in a frame to 1e-3, which PD reaches (the 10k
#: edge drag's buckling frame: 1.15 s with PD, 14.2 s with whole-sheet Gauss-Newton)
GN_FIRST_MEAN_STRAIN = 1e-2
#: Gauss-Newton runs only on sheets of at most this many vertices.  Above, one
#: factorisation costs more than a hundred PD steps (0.3 s at 10k vertices against
#: 2-3 ms) and from PD's hand-over point it did not lower the strain (relax case at
#: 10k: 2.0e-3 before, 2.2e-3 after five Gauss-Newton steps and 4 s).  At 1105
#: vertices (the benchmark's 1k drag) a step costs 17 ms against 0.2 ms for PD,
#: and PD with predict() keeps every frame at 30 steps under 1.5e-3 (median 2e-5).
GN_MAX_VERTICES = 1000
#: ... except in a long call (one asking more than PD_MAX iterations, or a tolerance
#: below SWITCH_STRAIN, which only Gauss-Newton reaches in its time), where PD
#: hands over to Gauss-Newton once it stops making progress on sheets of up to this
#: many vertices: a few factorisations cost less than thousands of stalled PD steps
#: (a Delaunay 90-degree sector of 1330 vertices closed into a cone: PD alone stalled
#: at strain 1.2e-3 after 3000 steps, 1.0 s; Gauss-Newton reached 6e-7 in 5 steps)
GN_LONG_CALL_MAX_VERTICES = 20000
#: ... and in a solve (pd.is_solve: more iterations than a frame's PD_FRAME_ITERATIONS,
#: or a tolerance below its SOLVE_TOLERANCE) on sheets of up to this many vertices.
#: Jittered Delaunay strips (bench.cases.jittered_rectangle, seed 1), two points held
#: at the short ends, `solve(1e-6)` with Simulator defaults, PD alone (the limit at
#: 20k) against Gauss-Newton allowed: after a 30-frame drag of one end to (0.6, 0.125,
#: 0.3), 20.5k vertices 10,000 steps, 38 s, strain 1.25e-4, against 10 steps, 3.1 s,
#: 7.8e-7; 30.5k 10,000 steps, 78 s, 5.0e-4, against 28 steps, 14 s, 9.9e-7; 50.7k
#: 186 s, 1.65e-4, against 301 steps (20 Gauss-Newton), 28 s, 3.3e-7 (1.1 GB); after a
#: jump of one end to (0.9, 0.125, 0.1), 20.5k 94 s, 4.8e-5, against 15 s, 3.4e-7.  Not
#: in frames (GN_LONG_CALL_MAX_VERTICES), whose 1000 iterations are long calls: the
#: 50.7k drag's frames with Gauss-Newton ended crumpled (99th percentile of the angles
#: between faces 25 degrees, against 7.9 with PD), and its solve then took 79 s.
#: With the factorisation split between two threads (solvers/cholesky.py): the 100k
#: strip's jump (``python bench/large_solve.py --sizes 100k --starts jump``) 290 steps
#: (90 Gauss-Newton, 131 factorisations), 210-266 s, 7.1e-7, 2.0 GB; a shaped Delaunay
#: cone of 97.7k vertices (``python bench/shape.py --size 100k``) 20 steps, 34-40 s,
#: 9.9e-7, 1.8 GB, where PD alone (the limit at 60k) ended 3000 steps at 4.9e-5 in 143 s
GN_SOLVE_MAX_VERTICES = 120000
#: on sheets too large for Gauss-Newton, a PD phase that stalls above the tolerance
#: hands over to Gauss-Newton on a patch: the vertices of every edge strained more than
#: PATCH_STRAIN_FRACTION of the max strain (and more than the tolerance), grown by
#: PATCH_RINGS rings, the rest of the sheet held where PD left it -- when the patch has
#: at most PATCH_MAX_VERTICES vertices.  What PD leaves above 1e-3 next to point
#: grabs, and after a release, is such a local error (a released 10k strip: PD held
#: at 2.0e-3 for 40 frames; two rounds on patches of 3.2k and 3.0k vertices gave 3e-4
#: in 1.2 s).  Three rings were too few: the patch's held border, strained 5e-4
#: by PD, left no isometric solution inside (1.4e-3 after four rounds).
#:
#: Only where the bending resists a fold at second order in its angle (the isometric
#: energy): a patch with a held border is rigid, so Gauss-Newton takes its strain out
#: by bending it, and the paper's bend links resist a fold only at fourth order -- next
#: to a point grab the patches folded the sheet by 5-13 degrees between neighbouring
#: faces a round, which the next frames' prediction carried on (45 degrees by the 8th
#: frame), and PD then stalled frame after frame.  The benchmark's 10k point drag (auto,
#: 1000 iterations to 1e-3 a frame, 120 frames) on jittered meshes of seeds 20261215,
#: 0, 1, 2: median frame 17.5, 317, 250, 236 ms with patches (seed 2 ending at 104
#: degrees), 17.0, 17.5, 18.0, 18.3 ms without (whole-sheet Gauss-Newton in these
#: 1000-iteration frames instead, since replaced there by PD to PD_MAX); its edge-held
#: twin on the jittered strip 34, 111, 51 ms (one frame at 1.2e-3), and 12.8, 11.4,
#: 11.4 ms.  With the isometric energy the patches stay (bench point-drag-isometric,
#: seeds 20261215 and 2: 13.4 and 8.9 ms, worst 17 and 10 degrees; without them 47 and
#: 54 ms, 99 and 117 degrees).  A released 10k strip (tests/test_stability_slow.py) gets
#: under 1e-3 at its 5th frame with PD alone.
PATCH_STRAIN_FRACTION = 0.25
PATCH_RINGS = 12
PATCH_MAX_VERTICES = 5000
#: a patch of more than this fraction of the free vertices is the whole sheet
PATCH_WHOLE_FRACTION = 0.5
#: ``_patch_steps``' answer when the patch is most of the sheet in a call where
#: whole-sheet Gauss-Newton runs
WHOLE_SHEET = -1
#: Gauss-Newton iterations on one patch before its edges are measured again
PATCH_ITERATIONS = 10
#: on a sheet above GN_MAX_VERTICES, whole-sheet Gauss-Newton after a PD phase runs
#: GN_CHUNK steps at a time and hands the frame back to PD once its progress per
#: second (ln of the error's drop) is below PD's over its last PD_CHECK steps: on a
#: square compressed by 20% (bench relax, 10k) Gauss-Newton took 25 s from 1e-4 to
#: 1e-5 where PD alone takes 14 s, and on its jittered Delaunay twin 400 s to 1.3e-3
GN_CHUNK = 3
#: ... and is judged first after this many chunks, on its rate since it began.  Not
#: with creases: PD caps their weight (GRADIENT_ROW_WEIGHT), so its minimum is not
#: the paper's and it cannot finish the frame (a 4.2k-vertex pop-up card's solve,
#: handed back, ended at strain 2.1e-2; Gauss-Newton converged in 340 steps), nor
#: with a stiff isometric energy, whose weight PD caps likewise (ENERGY_ROW_WEIGHT)
GN_CHUNKS_JUDGED = 2
#: a frame's whole-sheet Gauss-Newton above its tolerance after this many steps lays
#: the strained patch again once (solvers/relay.py): a knot of folds next to a grab,
#: which it crawls through.  bench/sessions.py's blob regrab of seed 1: a knot in its
#: 53rd frame (123 vertices laid again), then 2-17 instead of 51-560 Gauss-Newton steps
#: a frame; its frames 139-144 s -> 14 s in all, the slowest 32-36 s -> 2.5 s, none
#: over 1e-3 (2 before), and its solve 576 -> 5 iterations.  Of the 24 two-, three-grab
#: and regrab sessions only one more lays a patch (the cross's pinch of seed 1: 24.5
#: -> 13.1 s); the others run to the step as before
FRAME_RELAY_STEPS = 30
#: Gauss-Newton's progress is the drop from the phase's start to its best error so far,
#: as PD's is (its window's best), not to its last: its steps lower the energy while
#: the max strain jumps up and down by 2-5x from step to step.  Judged by its last
#: error, the jump of a 20.5k strip (GN_SOLVE_MAX_VERTICES) was handed back to PD 8
#: times, whose steps move the sheet to PD's own bending, and the solve ran out its
#: 10,000 steps at 6.5e-6 (95 s); by the best it converged, 3.4e-7 in 15-24 s.  And
#: after each hand-back Gauss-Newton's next turn is judged after twice as many chunks
#: (as PD's turns double, PD_CHECK): from PD's state its first steps raise the max
#: strain (PD's minimum bends the sheet otherwise), by 2-10x, and PD's next turn,
#: taking that out, looked fast.  The 30.5k strip's jump (bench/large_solve.py) was
#: handed back 8 times, 10,000 steps, 102 s, 5.9e-6; doubling, once, 251 steps, 31 s,
#: 2.6e-7 (45 Gauss-Newton steps in its second turn).  The jittered 10k square's
#: solve(1e-5) (bench relax-irregular, floor near 5e-5) stops flat sooner: 999 steps,
#: 23 s, 5.7e-4, against 654 steps, 63 s, 4.2e-4
#:
#: The rates are per second of an estimate of the work done (``_work``), not of the
#: wall clock: with the wall clock the hand-overs moved with the machine's load, and
#: one solve took other paths from run to run (the 30.5k jump of bench/large_solve.py:
#: 287 steps in one run, 529 in the next).  The estimate's prices, measured on 2
#: shared AMD EPYC cores (2026-12-24): a PD step PD_ENTRY_SECONDS per entry of PD's
#: factor (on its critical path where split, solvers/factor.py) and per link (the 10k
#: point drag: 224k + 60k entries, 1.16 ms); a
#: factorisation GN_OPERATION_SECONDS per operation (the 10k cone: 1.5e9, 53-80 ms),
#: and its back-substitution and assembly GN_ENTRY_SECONDS per entry of its factor
#: (5.9M: 10-14 ms), both measured on one thread.  A factorisation split between two
#: threads (solvers/cholesky.py) counts the operations and entries of its critical
#: path, the panels above plus the larger set (``path_operations``, ``path_entries``;
#: the same paths on the 20k, 30k and 50k jumps).  Each is counted when it runs, at its
#: own grab set's price.  A faster or slower machine scales them all alike
PD_ENTRY_SECONDS = 4e-9
GN_OPERATION_SECONDS = 4e-11
GN_ENTRY_SECONDS = 2e-9
#: a PD phase that slows down (STALL_RATIO) in a call with a tolerance still keeps the
#: frame while its last window's rate takes it to the tolerance for less work than
#: GN_WORTH whole-sheet factorisations: the least that Gauss-Newton's phase cost in
#: such solves, in the time of one of its factorisations (its analysis, assemblies,
#: polish sweeps and 9-18 factorisations): 14.2, 16.9 and 31.6 on jittered 10k squares
#: compressed by 20%, solve(1e-3), from PD's hand-overs at 1.1e-3 to 3.3e-3 (the
#: benchmark's relax-irregular and jittered_rectangle seeds 4 and 2).  The first,
#: handed over when PD slowed to 2.5% in 20 steps at 1.08e-3: 345 steps, 5 of them
#: Gauss-Newton's, 1.84-2.24 s; kept, PD reached it alone, 390 steps, 0.84-1.21 s.  The
#: jittered 10k edge drag (bench/meshes.py's four meshes, 120 frames to 1e-3, 1000
#: iterations each), PD / Gauss-Newton steps in all frames: two meshes the same, the
#: others 717 / 8 -> 737 / 11 and 674 / 12 -> 825 / 13, every frame under 1e-3; the
#: solves to 1e-5 and 1e-6, far from their tolerance, hand over as before
GN_WORTH = 14
#: Gauss-Newton's factorisation operations over PD's (the sums of the squared column
#: counts of their factors: 3 x 3 blocks and the bend links' fill), before Gauss-Newton's
#: own analysis: 102-151 on the benchmark's squares, jittered squares, cones (1k and 10k)
#: and its 10k point drag (operations of one thread; split, 56-84 at 10k)
GN_PER_PD_OPERATION = 125


@dataclass
class FramePhase:
    """Where the current frame stands."""

    pd: bool = True  # still in the PD phase
    pd_count: int = 0  # PD steps run in this frame
    pd_last: float = np.inf  # best max strain up to the last stall check
    pd_best: float = np.inf  # best max strain of the PD steps so far
    started: bool = False  # the frame's first step call happened
    used_gn: bool = False  # Gauss-Newton ran in this frame
    stalled: bool = False  # PD stopped making progress (or ran PD_MAX steps)
    patch_failed: bool = False  # the error was not local enough for a patch
    pd_rate: float | None = None  # PD's progress, ln(error drop) per second of work, last window
    window: tuple[float, float] | None = None  # (work, best error) of that window's start
    window_best: float = np.inf  # best error of the window's PD steps (or its start)
    window_steps: int = 0  # PD steps in the window
    handbacks: int = 0  # times Gauss-Newton, slower than PD, handed the frame back
    retry_at: int = 0  # PD runs to this pd_count before it hands over again
    gn_count: int = 0  # whole-sheet Gauss-Newton steps of the chunks in this frame
    relaid: bool = False  # the strained patch was laid again (FRAME_RELAY_STEPS)

    @property
    def pd_only(self) -> bool:
        """Gauss-Newton handed the frame back to PD at least once."""
        return self.handbacks > 0


class HybridSolver(Solver):
    """PD steps (``self.pd``), then Gauss-Newton (``self.gn``) on small sheets.

    Attributes:
        switch_strain, stall_ratio: the hand-over rule (SWITCH_STRAIN, STALL_RATIO).
        pd_steps, gn_steps: counts of each kind of step run (for the benchmark).
    """

    name = "hybrid"
    GN_MAX_VERTICES = GN_MAX_VERTICES

    def __init__(self, model: Model):
        super().__init__(model)
        self.pd = ProjectiveDynamics(model)
        self.gn = GaussNewtonSolver(model)
        self.patch_gn = GaussNewtonSolver(model)  # its own workspace: other grab sets
        self.patches = model.has_energy_rows  # see PATCH_RINGS
        self.patch_steps = 0
        self._patch_version = 0
        self._adjacency = None
        self._end = self._ended = None  # the last frame's end (positions, targets,
        # version) and its FramePhase
        self.switch_strain = SWITCH_STRAIN
        self.stall_ratio = STALL_RATIO
        self.gn_steps = 0
        self.frame = FramePhase()
        self._long_call = self._solve = self._pd_finishes = self._pd_to_pd_max = False
        # whether Gauss-Newton finished the frame before the last and the last (None:
        # no frame solved since the grab): PD and Gauss-Newton weight bending
        # differently, so the jump between their equilibria is no motion to carry on
        self._last_used_gn = self._prev_used_gn = None

    @property
    def pd_steps(self) -> int:
        return self.pd.steps

    def energy(self, x: np.ndarray, control: Control | None = None) -> float:
        """The paper's energy (the one Gauss-Newton minimises)."""
        return self.gn.energy(x, control)

    def rebuild(self, control: Control) -> None:
        self._last_used_gn = self._prev_used_gn = None

    def frame_budget(self) -> tuple[int, float]:
        """PD's budget (pd.PD_FRAME_ITERATIONS) where the frames are PD's: above
        GN_MAX_VERTICES, with no folds; else Gauss-Newton's (the base class's)."""
        if self.model.n_vertices > self.GN_MAX_VERTICES \
                and all(kind.linear for kind in self.model.rows):
            return PD_FRAME_ITERATIONS, PD_FRAME_TOLERANCE
        return super().frame_budget()

    def _gn_allowed(self) -> bool:
        n = self.model.n_vertices
        return n <= self.GN_MAX_VERTICES or (self._long_call and n <= GN_LONG_CALL_MAX_VERTICES) \
            or (self._solve and n <= GN_SOLVE_MAX_VERTICES)

    def _run_gn(self, state: State, control: Control, iterations: int,
                tolerance: float) -> int:
        """Whole-sheet Gauss-Newton steps, counted."""
        n = self.gn.step(state, control, iterations, tolerance)
        self.gn_steps += n
        self.frame.used_gn = self.frame.used_gn or n > 0
        return n

    def begin_frame(self) -> None:
        self.pd.begin_frame()
        self.gn.begin_frame()
        self._ended, self.frame = self.frame, FramePhase()

    def predict(self, state: State, control: Control, held: np.ndarray) -> bool:
        self.refresh(control)
        prev = self.pd.remember_start(state, control)
        before, self._prev_used_gn = self._prev_used_gn, self._last_used_gn
        if before is not None and before != self._last_used_gn:
            return False  # the last two frames were finished by different methods
        return self.pd.extrapolate(state.positions, prev, held)

    def step(self, state: State, control: Control, iterations: int,
             tolerance: float = 0.0) -> int:
        self.refresh(control)
        if not self.frame.started and self._still(state, control):
            self.frame = self._ended  # nothing moved: this frame goes on with the last
        done = self._step(state, control, iterations, tolerance)
        if not self._long_call and self.pd.has_folds:  # no strain pass on a drag's frames
            self.pd.end_frame(max_strain(state.positions, self.sheet.edges,
                                         self.sheet.edge_rest_length))
        self._last_used_gn = self.frame.used_gn
        self.pd.mark_end(state.positions)
        self._end = (state.positions.copy(), control.targets.copy(), control.version,
                     {k: v.copy() for k, v in control.row_target.items()})
        return done

    def _still(self, state: State, control: Control) -> bool:
        """The frame starts where the last ended, with the same grabs, targets and row
        targets (a sheet let go, or held still): its PD steps continue the last
        frame's, so that a stall over several frames is seen as one (and handed over).
        A fold's frame moves only its row targets: it is a new frame (taken for the
        last one, a 4.2k-vertex pop-up card ran PD alone through its fold, strain 94)."""
        end = self._end
        return (end is not None and self._ended is not None and end[2] == control.version
                and np.array_equal(end[1], control.targets)
                and end[3].keys() == control.row_target.keys()
                and all(np.array_equal(v, control.row_target[k]) for k, v in end[3].items())
                and np.array_equal(end[0], state.positions))

    def _patch_steps(self, state: State, control: Control, budget: int,
                     tolerance: float) -> int:
        """Gauss-Newton rounds on patches about the strained edges (PATCH_*), up to
        ``budget`` iterations; stops below the tolerance, or when the strained edges
        no longer fit in a patch, or a round does not lower the max strain."""
        x, sheet = state.positions, self.sheet
        e = sheet.edges
        if self._adjacency is None:
            n, ptr = self.model.n_vertices, sheet.neighbors_ptr
            self._adjacency = csr_matrix((np.ones(len(sheet.neighbors)), sheet.neighbors, ptr),
                                         shape=(n, n))
        held = np.zeros(self.model.n_vertices, bool)
        held[control.grabbed] = True
        done = 0
        error = residual(self, x, control)  # a round must lower this, rows and all
        while done < budget:
            strain = edge_strain(x, e, sheet.edge_rest_length)
            worst = float(strain.max())
            if not worst > tolerance:
                break
            patch = np.zeros(self.model.n_vertices)
            patch[e[strain > max(tolerance, PATCH_STRAIN_FRACTION * worst)].ravel()] = 1.0
            for _ in range(PATCH_RINGS):
                patch = patch + self._adjacency @ patch
            free = (patch > 0) & ~held
            if not 0 < free.sum() <= PATCH_MAX_VERTICES:
                break
            before = x.copy()
            rounds = min(PATCH_ITERATIONS, budget - done)
            if free.sum() > PATCH_WHOLE_FRACTION * (~held).sum():
                # the patch is most of the sheet: the whole sheet's pattern is made once
                # (a patch's, every round: a 4.2k-vertex pop-up card spent 17 s of its
                # 56 s fold making patterns and their analyses); in a solve, the
                # whole-sheet phase takes it, with its own judgement of progress
                if done == 0 and self._gn_allowed():
                    return WHOLE_SHEET
                n = self._run_gn(state, control, rounds, tolerance)
            else:
                fixed = np.flatnonzero(~free)
                self._patch_version -= 1  # never a Control's own version (those count up)
                sub = Control(fixed, x[fixed].copy(), control.row_target,
                              control.row_scale, self._patch_version)
                n = self.patch_gn.step(state, sub, rounds, tolerance)
            self.patch_steps += n
            done += max(n, 1)
            after = residual(self, x, control)
            if not after < error:
                x[:] = before  # the round did not help: PD's result stands
                break
            error = after
        return done

    def _step(self, state: State, control: Control, iterations: int, tolerance: float) -> int:
        pd, f, x = self.pd, self.frame, state.positions
        tight = 0.0 < tolerance < self.switch_strain  # only Gauss-Newton gets there
        self._long_call = int(iterations) > PD_MAX or tight
        self._solve = is_solve(iterations, tolerance)
        # PD keeps its Anderson history through a rejected step (pd.is_solve)
        # where it finishes a solve itself; not where it leads Gauss-Newton in, whose
        # hand-over waits for PD's stall (bench relax, 10k, the chunk from 1.5e-4 to
        # 1e-5: 8.3e-6 against 7.6e-5 with the history kept)
        self._pd_finishes = self._solve and not (tight and self._gn_allowed())
        self.pd.refresh(control)
        # a frame next to point grabs, where Gauss-Newton folds the paper (PD_MAX)
        self._pd_to_pd_max = not tight and not self.patches and pd.point_grabs.size > 0 \
            and self.model.n_vertices > self.GN_MAX_VERTICES
        if pd.nothing_free:
            return 0
        budget = int(iterations)
        strain = residual(self, x, control)
        if not f.started:
            f.started = True
            if self._gn_allowed() and (tight or self.model.n_vertices <= self.GN_MAX_VERTICES) \
                    and pd.mean_strain(x) < GN_FIRST_MEAN_STRAIN:
                f.pd = False  # a small error, and Gauss-Newton is what gets there: GN first
        done, strain = self._pd_phase(x, control, budget, tolerance, strain)
        if done < budget and f.stalled and self.model.n_vertices > self.GN_MAX_VERTICES:
            # a sheet too large for Gauss-Newton frames: on a patch, if the error is local
            # and the bending resists a fold; else the whole sheet, where it may run
            n = self._patch_steps(state, control, budget - done, tolerance) if self.patches \
                else WHOLE_SHEET if self._gn_allowed() else 0
            done += max(n, 0)
            if n == 0:  # it is not: PD goes on, up to PD_MAX steps in a long call
                f.pd, f.patch_failed = True, True
                more, strain = self._pd_phase(x, control, budget - done, tolerance, strain)
                done += more
        if done < budget and self._gn_allowed() and not f.pd:
            done += self._gn_phase(state, control, budget - done, tolerance)
        return done

    def _gn_phase(self, state: State, control: Control, budget: int, tolerance: float) -> int:
        """Gauss-Newton on the whole sheet.  On a sheet above GN_MAX_VERTICES, after a PD
        phase, it runs GN_CHUNK steps at a time and hands the frame back to PD once its
        progress per second of work falls below PD's last (GN_CHUNK, GN_CHUNKS_JUDGED); PD gives
        it back when it stalls again, after twice as many steps as the time before, and
        Gauss-Newton's next turn is judged after twice as many chunks."""
        f, x = self.frame, state.positions
        if f.pd_rate is None or self.model.n_vertices <= self.GN_MAX_VERTICES \
                or self.pd.capped_rows:
            return self._run_gn(state, control, budget, tolerance)
        done = 0
        while done < budget:
            chunks = 0
            t0, error = self._work(), residual(self, x, control)
            best = error
            while done < budget:
                chunk = min(GN_CHUNK, budget - done)
                n = self._run_gn(state, control, chunk, tolerance)
                done += n
                chunks += 1
                if n < chunk:  # at the tolerance (or nothing free)
                    return done
                f.gn_count += n
                if f.gn_count >= FRAME_RELAY_STEPS and not (f.relaid or self._solve):
                    f.relaid = True  # once a frame
                    held = np.zeros(self.model.n_vertices, bool)
                    held[control.grabbed] = True
                    if relay_patch(self.sheet, x, held) > 0:
                        self.frames_relaid += 1
                        self.gn.begin_frame()  # another start: its progress afresh
                # the rate since the phase began, judged from the second chunk: from a
                # stretched start Gauss-Newton's first steps lower the energy, not yet
                # the max strain.  By the best error (GN_CHUNKS_JUDGED)
                after = residual(self, x, control)
                best = min(best, after)
                spent = self._work() - t0
                rate = np.log(error / best) / spent if best < error and spent > 0 else 0.0
                if chunks >= GN_CHUNKS_JUDGED * 2 ** f.handbacks and not rate >= f.pd_rate:
                    break
            else:
                return done
            f.handbacks += 1
            f.pd = True
            f.retry_at = f.pd_count + PD_CHECK * 2 ** f.handbacks
            # PD's rate is measured afresh over this turn, from where Gauss-Newton left
            # the sheet: judged by the rate of its first window, PD kept a 10k relax
            # (bench, to 1e-6) for turns of up to 5120 steps that did not lower the
            # strain at all (6.67e-6 -> 6.67e-6), and the solve took 77 s
            self._open_window(f, after)
            more, _ = self._pd_phase(x, control, budget - done, tolerance, after)
            done += more
            if f.pd or more == 0:
                break  # PD ran to the budget or the tolerance
            # PD stalled again: Gauss-Newton once more (a fuzzed 1.5k-vertex cut sheet's
            # solve, handed back for good, ran PD for 5000 steps and ended at 1.1e-3)
        return done

    def _pd_cheaper_than_gn(self, f: FramePhase, tolerance: float) -> bool:
        """PD, slow as it is, reaches the tolerance at its last window's rate for less
        work than GN_WORTH factorisations of the whole sheet's Gauss-Newton matrix
        (where Gauss-Newton on the whole sheet would take over, not on a patch)."""
        if self.patches or not (tolerance > 0 and f.pd_rate and f.pd_rate > 0):
            return False
        left = float(np.log(max(f.pd_best / tolerance, 1.0))) / f.pd_rate
        return bool(left < GN_WORTH * self._factorisation_work())

    def _factorisation_work(self) -> float:
        """One Gauss-Newton factorisation of the whole sheet, in estimated seconds of
        work: the analysis of the pattern Gauss-Newton used last (a frame's or a solve's),
        else from PD's factor (GN_PER_PD_OPERATION), which prices a frame's pattern: 2-4
        times a solve's (newton ``_build_pattern``: no bend couplings).  GN_WORTH was
        measured at a frame's price, so a solve's first hand-over is judged on it."""
        ch = self.gn.pattern.cholesky if self.gn.pattern is not None else None
        if ch is not None:
            return _gn_seconds(ch.path_operations, ch.path_entries)
        return _gn_seconds(GN_PER_PD_OPERATION * self.pd._lu.operations, 0)

    def _work(self) -> float:
        """The work done so far, in estimated seconds (PD_ENTRY_SECONDS,
        GN_OPERATION_SECONDS, GN_ENTRY_SECONDS): the clock of the hand-overs."""
        gn = self.gn
        return PD_ENTRY_SECONDS * self.pd.work_entries \
            + _gn_seconds(gn.work_operations, gn.work_entries)

    def _measure_pd(self, f: FramePhase) -> None:
        """PD's progress since the window's start, ln(error drop) per second of work,
        and a new window; a window of fewer than PD_CHECK steps (a hand-over between
        checks) keeps the last rate."""
        now, (t0, best0) = self._work(), f.window
        if f.pd_rate is None or f.window_steps >= PD_CHECK:
            f.pd_rate = float(np.log(best0 / f.window_best) / (now - t0)) \
                if f.window_best < best0 and now > t0 else 0.0
        f.window, f.window_steps = (now, f.window_best), 0

    def _open_window(self, f: FramePhase, error: float) -> None:
        """PD's next window starts now, at ``error``."""
        f.window, f.window_best, f.window_steps = (self._work(), error), error, 0

    def _pd_phase(self, x: np.ndarray, control: Control, budget: int, tolerance: float,
                  strain: float) -> tuple[int, float]:
        """PD steps until the tolerance, the budget, or a hand-over (f.pd turns False;
        f.stalled when PD stopped making progress); returns (steps, error)."""
        pd, f = self.pd, self.frame
        done = 0
        if f.pd:
            start, start_strain = x.copy(), strain
            pd.local = None  # x may have been moved since the last call (targets)
        if f.pd and f.window is None:
            self._open_window(f, strain)
        while f.pd and done < budget:
            if tolerance > 0 and strain < tolerance:
                break
            if strain < self.switch_strain and self._gn_allowed() \
                    and f.pd_count >= f.retry_at:
                f.pd = False
                self._measure_pd(f)
                break
            pd.anderson_step(x, control, restart=not self._pd_finishes, frame=not self._solve)
            done += 1
            f.pd_count += 1
            strain = residual(self, x, control, pd.local.strain)  # the local step measured it
            f.pd_best = min(f.pd_best, strain)
            f.window_best = min(f.window_best, strain)
            f.window_steps += 1
            if not np.isfinite(strain):
                f.pd = False
            elif f.pd_count < f.retry_at:
                pass  # Gauss-Newton was slower: PD's turn
            elif f.pd_count >= PD_MAX and (self._gn_allowed() or not f.patch_failed):
                f.pd, f.stalled = False, True
                self._measure_pd(f)
            elif f.patch_failed:
                pass  # PD goes on: Gauss-Newton only on a small sheet or after PD_MAX
            elif f.pd_count % PD_CHECK == 0 and not self._pd_to_pd_max:
                self._measure_pd(f)
                # max strain oscillates under Anderson mixing: judge progress by the best
                if f.pd_best > self.stall_ratio * f.pd_last \
                        and not self._pd_cheaper_than_gn(f, tolerance):
                    f.pd, f.stalled = False, True
                f.pd_last = f.pd_best
            if not f.pd and not strain < start_strain:
                x[:] = start  # PD made it worse: hand over the frame's start
                strain = start_strain
        return done, strain


def _gn_seconds(operations: float, entries: float) -> float:
    """Gauss-Newton's work in estimated seconds: its factorisations' operations and its
    factors' entries (GN_OPERATION_SECONDS, GN_ENTRY_SECONDS)."""
    return GN_OPERATION_SECONDS * operations + GN_ENTRY_SECONDS * entries

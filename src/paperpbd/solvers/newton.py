"""Global Gauss-Newton (Levenberg-Marquardt) solver on the paper's least-squares energy.

E(x) = 0.5 * rho * sum_edges C^2 + 0.5 * k * sum_bend min(C, 0)^2 + sum_rows 0.5 w c^2,
with grabbed vertices eliminated and rho = STRETCH_PENALTY * max(1, k): stretch (and
every hard row) is a stiff penalty, so at convergence edge strain sits orders of
magnitude below the bend compression that balances it.  Every iteration solves one
sparse linear system, which propagates a correction across the whole sheet at once
(the global error local sweeps cannot remove), then POLISH_SWEEPS hard stretch-only
Gauss-Seidel sweeps remove what the penalty leaves (its strain floor, ~1e-7) and the
local error of very short or sliver edges, whose absolute length errors the
least-squares energy barely sees.

The sparsity pattern depends only on the grab set and on whether the call is a frame or
a solve (a solve's matrix leaves out the bend links' couplings: ``_build_pattern``):
each is built once per grab set and every iteration refills its values in place.  The
matrix is factored by our supernodal Cholesky (solvers/cholesky.py) with its symbolic
analysis made once per pattern (a 1.3k-vertex Delaunay cone's matrix: 4.8 ms against
SuperLU's 32 ms; 10k: 86 ms against 0.53 s, ``python bench/factorisations.py``); where a
damped matrix is not numerically positive definite, by SuperLU's LU.  (A backtracking
line search on a rejected step, instead of a new factorisation with more damping, was
tried: the strip drag took 327 Gauss-Newton iterations instead of 141.)  A rejected step
first gets its geodesic correction, one more back-substitution (CORRECTION_MAX); it
covers the distance links, whose second-order stretch under large turns is what rejects
steps, while the rows (creases, glue) enter linearly.  (Applying the correction to every
step, not only rejected ones, halved a net's iterations but left the 1k drags'
3-iteration frames more stretched: 5.9e-3 -> 1.8e-2.)

The Levenberg-Marquardt damping is not the identity but mostly the graph Laplacian of
the stretch edges (DAMPING_METRIC): it resists a step's relative motion of neighbours,
not its motion.  The damping is what a frame's few iterations minimise besides the
stretch, since paper bends with a weight 1e-7 to 1e-14 of the stretch penalty, far
below any damping: with the identity the frames moved each vertex as little as the
grabs allowed, so the sheet next to a held point stayed where it was while the rest
turned, and the hinge between them folded a little more every frame (an 855-vertex
jittered strip held at one vertex of each short end, one carried over a quarter turn
in 60 frames of 30 iterations to 1e-4: 155 degrees between neighbouring faces, 174
with the isometric energy; with the Laplacian 15 and 18, every frame under 1e-4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csc_matrix

from paperpbd.core.jit import one_blas_thread
from paperpbd.model import Model
from paperpbd.solvers.base import Solver, residual, row_target, row_weights
from paperpbd.solvers.cholesky import NotPositiveDefinite, SparseCholesky, block_csr
from paperpbd.solvers.factor import symmetric_lu
from paperpbd.solvers.kernels import entry_slots, stretch_laplacian
from paperpbd.state import Control, State

#: stretch weight over the largest bend weight: high enough that the penalty's strain
#: floor (~1e-7) sits below every tolerance a scene asks for, low enough that the
#: Gauss-Newton matrix stays well conditioned in double precision
STRETCH_PENALTY = 1e7
#: hard stretch-only sweeps after each accepted step (remove the penalty's floor)
POLISH_SWEEPS = 2
#: ... and after a step that could not lower the energy (the penalty's floor reached)
STALLED_SWEEPS = 20
#: ... which may take back at most this fraction of what the accepted step gained:
#: against a crease that fights the bending, they undid it all and the two cycled for
#: ever (a creased square, isometric weight 1: stuck at strain 5.9e-3, with the guard
#: 1.6e-3, the energy's minimum); 0.5 kept too little of their work (a released
#: random sheet, tests/test_fuzz.py, stalled at 6.7e-3)
POLISH_GIVE_BACK = 0.9
#: Levenberg-Marquardt damping, relative to the mean diagonal: start, floor, ceiling,
#: and the factors it is divided by after an accepted step / multiplied by after a
#: rejected one (Nielsen's classic 1/3 and 10)
DAMPING_START, DAMPING_MIN, DAMPING_MAX = 1e-6, 1e-12, 1e6
DAMPING_DOWN, DAMPING_UP = 3.0, 10.0
#: the damping's metric: the graph Laplacian of the stretch edges (uniform weights, as
#: the stretch's own on absolute length errors), scaled to a mean diagonal of 1, plus
#: DAMPING_METRIC times the identity, which keeps it positive definite on pieces with
#: no grab and damps what the Laplacian barely sees (a piece's translations, its
#: smoothest modes).  Measured on the point-grab strip of the module docstring (final
#: max dihedral in degrees, bend links / isometric energy): the identity alone 155 / 174;
#: DAMPING_METRIC 1: 126 / 170; 0.1: 51 / 52; 1e-2: 15 / 18; 1e-3 and 1e-4: 12 / 13,
#: every frame under 1e-4 in each.  Random sheets dragged to random targets, solved,
#: then released and solved (tests/test_fuzz.py, seeds 0-47): the loaded solves ended
#: over 1e-3 in 3 runs (7 with the identity), every released one under 2e-5 (with the
#: identity two stayed at 1.1e-4 and 1.2e-4), in 25% fewer iterations (seeds 12-47)
DAMPING_METRIC = 1e-2
#: factorisations tried per iteration before it gives up lowering the energy
MAX_FACTORISATIONS = 8
#: a step the energy rejects gets its geodesic correction (Transtrum & Sethna 2012,
#: "Geodesic acceleration and the small-curvature approximation for nonlinear least
#: squares": what the step stretches the links beyond the linear, taken back with the
#: same factorisation) before a new factorisation with more damping -- when the
#: correction is at most this fraction of the step (their 2|a|/|v| <= 0.75).  A large
#: turn's rejected steps are mostly that stretch: factorisations, shaped 1.3k-vertex
#: Delaunay cone 16 -> 11, bumpy-sphere net 847 -> 224.  Without the bound, corrected
#: steps carried a creased strip fighting isometric weight 10 onto another branch
#: (fold -28 instead of 78 degrees, tests/test_material_shape.py)
CORRECTION_MAX = 0.375
#: ... and when it gains at least this fraction of what the step's quadratic model
#: predicts (the classic trust-region ratio): with any gain accepted, corrected steps
#: that barely lowered the energy ended a fuzzed drag's solve flat at 1.5e-2
#: (tests/test_fuzz.py seed 0; plain LM 3e-7, with the ratio 1e-6)
ACCEPT_RATIO = 0.25
#: above this damping the matrix gains the stretched links' geometric stiffness
#: (constraints/links.py ``add_geometric_stiffness``): a damping 100 times its start
#: says the Gauss-Newton model misses curvature, and a stretched edge's resistance to
#: turning is the part it misses that is safe to add (positive semi-definite).  Random
#: drags of small random sheets, then a release (tests/test_fuzz.py, seeds 0-47): 3 of
#: 48 released sheets stayed stretched (6.6e-2 after 51 iterations, the damping held
#: at 1e-2), none with it; the solves still grabbed that end above 1e-3 (random
#: targets can lock a random triangulation): 5 of 45 before, 7 of 48 with it.  Always
#: on: 4 of 48, but the shaped 1.3k cone took 28 steps instead of 10; from a damping
#: of 1e-3: 8 of 48, and the bundled strip's free drag ended at 1.4e-2
GEOMETRIC_DAMPING = 1e-4
#: a call with a tolerance stops once FLAT_ITERATIONS iterations in a row took neither
#: the residual nor the energy below PROGRESS of its best: the energy's minimum is not
#: within the tolerance (an isometric bending weight against the stretch penalty left
#: a 10k elastica at strain 3.8e-4, and a solve to 1e-6 then ran its whole cap --
#: thousands of iterations of 0.3 s).  The energy too: from PD's end, a creased sheet's
#: residual first rises to Gauss-Newton's own path and takes more than 50 steps to come
#: back while the energy falls 1-2% a step (a 4.2k-vertex pop-up card stopped at 2.4e-4)
PROGRESS = 0.99
FLAT_ITERATIONS = 50
#: a call with a tolerance starts with the stretch penalty (and every hard row) this
#: much softer, while the residual is above SOFT_ABOVE and, of the last SOFT_FLAT
#: iterations, one at least lowered that energy by more than 1 - PROGRESS.  Under large
#: rotations (flaps turned about their creases) the stiff penalty holds each linearised
#: step to the length it stretches at second order: from a PD end a 4.2k-vertex pop-up
#: card took 340 Gauss-Newton steps to converge, with a penalty 100 times softer 60.
#: Only on a sheet with creases: on a released, crumpled sheet the soft phase ended
#: stretched (its floor against the bending, strain 2.9e-2) and the stiff one then did
#: not reach 1e-3 in 300 iterations (tests/test_fuzz.py, seed 7; stiff from the start,
#: it does)
SOFT_PENALTY = 1e-2
SOFT_ABOVE = 1e-3
SOFT_FLAT = 5
#: ... and goes on with it FLOOR_BOOST times stiffer when it goes flat within
#: FLOOR_NEAR times the tolerance: the penalty's own strain floor (the bundled strip's
#: solve to 1e-6 after a drag sat at 1.07e-6 with another BLAS rounding; 3e7
#: converges in 2 iterations).  Not from the start: 1e8 throughout left the isometric
#: elastica (tests/test_isometric_elastica.py) at 2.1e-3
FLOOR_BOOST = 10.0
FLOOR_NEAR = 10.0
#: a call with a tolerance, once an accepted step leaves the residual within FINISH_NEAR
#: times it, tries up to FINISH_SWEEPS hard stretch sweeps (FINISH_CHUNK at a time,
#: while each chunk lowers the residual) and keeps them if they reach it: what the
#: last Gauss-Newton steps of a solve remove is mostly a few edges' strain, which the
#: local sweeps remove for a fraction of a factorisation.  Shaped Delaunay cones to
#: 1e-6 (bench/shape.py): 9884 vertices 16 -> 10 Gauss-Newton steps (2.6-2.9 -> 2.1-2.3 s),
#: 1271 vertices 9 -> 7, the same shape error (1.28e-4 and 8.4e-4 of the slant), energy
#: 0.2% higher.  A solve's tolerance is on strain alone, so one that ends this way may
#: leave its bending less settled than Gauss-Newton's next steps would (fig12a_twist.json:
#: energy 8.2e-7 -> 1.5e-6, its shape error against the exact roll 3.22e-3 -> 3.17e-3;
#: strip_edge_move.json and house_curve.json the same to 4 digits).  Only
#: in solves: frames to 1e-4 (the 855-vertex point drag of bench/small_point_drag.py) ran
#: no faster, and ended less far below their tolerance (two_pieces_placed.json's last
#: frame 7.1e-5 against 1.8e-5)
FINISH_NEAR = 30.0
FINISH_SWEEPS = 100
FINISH_CHUNK = 10
#: a solve whose residual is within TAIL_NEAR times its tolerance (its tail) picks by
#: strain, which its tolerance is on, where the energy allows: an accepted step also
#: gets its geodesic correction (one more back-substitution), kept if it lowers the
#: strain and the energy stays below the step's start, and the hard sweeps after it are
#: kept only if they lower the strain.  There the strain left is a few edges' second
#: order stretch, the edges a step turns most: the shaped 98k-vertex Delaunay cone's
#: ring of edges about the apex (0.003 of the mean edge) bounced between 1e-5 and 3e-4
#: for its last ten steps, and the sweeps undid what a correction had removed (7.3e-7
#: -> 1.3e-6).  Its solve to 1e-6 (bench/shape.py): 20 -> 13 steps; the 10k cylinder 4
#: -> 3, the 1.3k and 10k cones 7 and 9 as before; fig11_compress.json's solve after
#: its frames 15 -> 1 (energy 3.53e-3 -> 3.62e-3: it stops sooner).  Within 30 times:
#: the 98k cone 20 steps; 300 and 1000: 13; in every step of a solve: the 10k cone 9
#: -> 21 (far from the solution the strain is not what a step should lower)
TAIL_NEAR = 100.0
#: a call with a tolerance below this is a solve, not a frame (whose default tolerance,
#: base.FRAME_TOLERANCE, it is): it gets the finishing sweeps (FINISH_NEAR) and a matrix
#: without the bend links' couplings (``_build_pattern``)
SOLVE_BELOW = 1e-4


@dataclass
class Progress:
    """How a call with a tolerance has progressed, kept for the next call of the same
    frame: the hybrid solver runs Gauss-Newton GN_CHUNK steps a call, and a floor that
    only FLAT_ITERATIONS steps in a row can show was never seen (a 1.1k-vertex jittered
    square compressed by 20%, bench relax-irregular: 9600 steps, 95 s, each chunk lowering
    the strain by a fraction of a percent, from 2.6e-4 to 6.7e-5)."""

    version: int  # the Control's
    penalty: float = 1.0  # the stretch penalty's scale in use
    soft: bool = False  # still in the soft start (SOFT_PENALTY)
    last_soft: float = np.inf  # the soft energy's best
    soft_flat: int = 0  # soft iterations in a row without progress
    boost: float = 1.0  # FLOOR_BOOST once the penalty's floor was seen
    best: float = np.inf  # best residual
    best_energy: float = np.inf  # best energy at this penalty
    flat: int = 0  # iterations in a row without progress


@dataclass
class Pattern:
    """The sparsity pattern of a Gauss-Newton matrix and what is made on it once per grab
    set (``GaussNewtonSolver._build_pattern``, a solve's or a frame's); every iteration
    refills ``data`` and ``grad`` in place."""

    slots: list  # each kind's (K, A, A, 3, 3) entry slots (the links' (L, 4, 3, 3))
    diag_slot: np.ndarray  # the diagonal's entries
    node_keys: np.ndarray  # the vertex pairs' keys, row * n + column, sorted
    indptr: np.ndarray  # CSR of the unknowns (int32)
    indices: np.ndarray
    data: np.ndarray  # the matrix's values
    grad: np.ndarray  # the energy's gradient
    metric_slot: np.ndarray  # the damping metric's nonzero entries in ``data``
    metric: np.ndarray  # ... their values
    metric_matrix: csc_matrix  # the metric as a matrix
    cholesky: SparseCholesky | None = None  # its analysis, made at the first factorisation


class GaussNewtonSolver(Solver):
    name = "newton"

    def __init__(self, model: Model):
        super().__init__(model)
        links = model.links
        self.w_bend = max(self.bend_stiffness, 0.0)
        self.w_stretch = STRETCH_PENALTY * max(1.0, self.w_bend)
        # uniform weights on absolute length errors: weighting by strain, (mean edge /
        # L_e)^2, was tried for sliver meshes and made their drags worse (its conditioning)
        self.link_weight = np.where(links.is_bend, self.w_bend, self.w_stretch)
        self.damping = DAMPING_START
        # what the factorisations tried so far cost (hybrid's clock), each at its own
        # pattern's price: their operations, and their factors' entries (a solve each)
        self.work_operations, self.work_entries = 0.0, 0
        self._polish_links = links.stretch_only()
        self._folds = any(not kind.linear for kind in model.rows)  # creases: SOFT_PENALTY
        self._edge_lam = np.zeros(self.sheet.n_edges)
        self.pattern: Pattern | None = None  # the pattern in use
        self._patterns: dict[bool, Pattern] = {}  # a solve's and a frame's, once made
        self._progress = None  # a call with a tolerance: its Progress, for the next call

    def rebuild(self, control: Control) -> None:
        free = self.inv_mass > 0
        self.dof = -np.ones(self.model.n_vertices, np.int64)
        self.dof[free] = 3 * np.arange(int(free.sum()))
        self.n_dof = 3 * int(free.sum())
        # the sparsity patterns, built at the first iteration that needs each
        self.pattern, self._patterns = None, {}

    def begin_frame(self) -> None:
        self._progress = None

    def _use_pattern(self, solve: bool) -> Pattern:
        """The sparsity pattern (and its analysis) of a solve's matrix or a frame's, each
        built once per grab set: a scene's frames and solves take turns."""
        if solve not in self._patterns:
            self._patterns[solve] = self._build_pattern(solve)
        self.pattern = self._patterns[solve]
        return self.pattern

    def _build_pattern(self, solve: bool) -> Pattern:
        """CSR pattern of J^T J over every kind, and each kind's (K, A, A, 3, 3) slots (the
        links' in their kernel's (L, 4, 3, 3) layout, ii, jj, ij, ji).

        In a solve's pattern (``solve``) the bend links keep their diagonal
        blocks (ii, jj) and lose their couplings (ij, ji): the step's matrix then has the
        stretch edges' sparsity, while the energy and its gradient stay exact, so the
        steps still go down the paper's energy and the acceptance test guards them.  In
        a solve bending weighs 1e-7 of the stretch and the tolerance is on strain alone;
        the couplings join vertices two apart and cost most of a factorisation (a
        shaped 10k Delaunay cone: L's entries 3.36M -> 1.77M, its operations 7.8e8 ->
        2.1e8).  Measured in one process, alternating, medians of 3
        (bench/shape.py's solves to 1e-6, shaped): the 10k cone 1.05 -> 0.40 s, 10 -> 9
        iterations, the 1.3k cone 58 -> 35 ms, the 10k cylinder 0.57 -> 0.36 s, the
        same shape errors to 2 digits; the 100k cone 33.5 -> 14.6 s.  Not in frames:
        their few iterations are where the couplings keep the sheet from folding next
        to a grab (tests/test_converge.py's fuzzed cut sheets folded past 80 degrees,
        four of twenty).

        Made on vertex pairs (the 3 x 3 blocks) and expanded: nine times fewer keys to
        sort than the unknowns' pairs (a 1.3k-vertex cone: 6 ms against 20 ms).  Block
        row I holds its blocks' columns in order, so unknown (3 I + a, 3 J + c) sits at
        9 ptr[I] + 3 a deg(I) + 3 rank(J) + c."""
        nv = max(self.n_dof // 3, 1)
        node = np.where(self.dof >= 0, self.dof // 3, -1)
        pairs, valid_of = [], []
        for n_kind, kind in enumerate(self.model.kinds):
            d = node[kind.verts]  # (K, A)
            if n_kind == 0:  # the links: their kernel's (ii, jj, ij, ji) blocks, (L, 4)
                bi, bj = d[:, [0, 1, 0, 1]], d[:, [0, 1, 1, 0]]
            else:  # (K, A, A)
                bi, bj = np.broadcast_arrays(d[:, :, None], d[:, None, :])
            valid = (bi >= 0) & (bj >= 0)
            if n_kind == 0 and solve:
                valid[self.model.links.is_bend, 2:] = False  # the bend couplings
            pairs.append((bi * nv + bj)[valid])
            valid_of.append(valid)
        diag = np.arange(self.n_dof // 3)
        uniq, inv = np.unique(np.concatenate([*pairs, diag * nv + diag]), return_inverse=True)
        inv = inv.ravel()
        bptr = np.concatenate([[0], np.cumsum(np.bincount(uniq // nv, minlength=nv))])
        brow = uniq // nv
        deg = np.diff(bptr)
        # slot of unknown (a, c) of each block: (U, 3, 3)
        r3 = np.arange(3)
        block_slot = (9 * bptr[brow] + 3 * (np.arange(len(uniq)) - bptr[brow]))[:, None, None] \
            + 3 * r3[None, :, None] * deg[brow][:, None, None] + r3[None, None, :]
        slots, at = [], 0
        for valid in valid_of:
            n = int(valid.sum())
            slots.append(entry_slots(valid.ravel(), block_slot, inv[at: at + n])
                         .reshape(valid.shape + (3, 3)))
            at += n
        diag_slot = block_slot[inv[at:]][:, r3, r3].ravel()
        indptr, indices = block_csr(bptr, uniq % nv, 3)
        indptr, indices = indptr.astype(np.int32), indices.astype(np.int32)
        size = 9 * len(uniq)
        # the damping's metric (DAMPING_METRIC): its nonzero entries in the data
        metric = stretch_laplacian(slots[0], self.model.links.is_bend, size)
        metric /= float(metric[diag_slot].mean())  # every free vertex has an edge
        metric[diag_slot] += DAMPING_METRIC
        metric_slot = np.flatnonzero(metric)
        metric_matrix = csc_matrix((metric, indices, indptr), shape=(self.n_dof, self.n_dof))
        return Pattern(slots, diag_slot, uniq, indptr, indices, np.zeros(size),
                       np.zeros(self.n_dof), metric_slot, metric[metric_slot], metric_matrix)

    def _weights(self, control: Control, scale: float = 1.0) -> list:
        """Every kind's weights, the stretch penalty (and hard rows) times ``scale``."""
        hard = self.w_stretch * scale
        links = self.link_weight if scale == 1.0 else \
            np.where(self.model.links.is_bend, self.w_bend, hard)
        return [(links, None)] + [(row_weights(r, control, hard), row_target(r, control))
                                  for r in self.model.rows]

    def energy(self, x: np.ndarray, control: Control | None = None,
               weights: list | None = None) -> float:
        control = Control() if control is None else control
        weights = self._weights(control) if weights is None else weights
        return sum(kind.energy(x, w, t) for kind, (w, t)
                   in zip(self.model.kinds, weights, strict=True))

    def step(self, state: State, control: Control, iterations: int,
             tolerance: float = 0.0) -> int:
        # BLAS on one thread throughout, not only in the factorisations: after a numpy
        # product of a long vector on two threads (the step's dot products and norms)
        # OpenBLAS's second thread spins on the other core for a while, and a split
        # factorisation's second thread waits for it (the 10k cone: 50 ms a
        # factorisation in its solve, against 29 ms alone)
        with one_blas_thread():
            return self._steps(state, control, iterations, tolerance)

    def _steps(self, state: State, control: Control, iterations: int,
               tolerance: float) -> int:
        self.refresh(control)
        x = state.positions
        if self.n_dof == 0:
            return 0
        free = self.dof >= 0
        done = 0
        in_solve = 0 < tolerance < SOLVE_BELOW
        pat = self._use_pattern(in_solve)
        p = self._progress
        if not (tolerance > 0 and p is not None and p.version == control.version):
            p = Progress(control.version, soft=tolerance > 0 and self._folds)
        self._progress = p if tolerance > 0 else None
        weights = self._weights(control, p.penalty)
        while done < int(iterations):  # the boost below takes no iteration of the budget
            tail = False
            if tolerance > 0:
                r = residual(self, x, control)
                if r < tolerance:
                    break
                tail = in_solve and r < TAIL_NEAR * tolerance
                if p.soft and not r > SOFT_ABOVE:
                    p.soft = False
                if (SOFT_PENALTY if p.soft else p.boost) != p.penalty:
                    p.penalty = SOFT_PENALTY if p.soft else p.boost
                    weights = self._weights(control, p.penalty)
                    p.best_energy = np.inf  # another energy
            pat.data[:] = 0.0
            pat.grad[:] = 0.0
            e0 = 0.0
            for kind, slots, (w, t) in zip(self.model.kinds, pat.slots, weights, strict=True):
                e0 += kind.assemble(x, w, self.dof, slots, pat.data, pat.grad, t)
            if p.soft:
                # the soft energy's floor: the stiff penalty from here on
                p.soft_flat = 0 if e0 < PROGRESS * p.last_soft else p.soft_flat + 1
                p.soft, p.last_soft = p.soft_flat < SOFT_FLAT, min(p.last_soft, e0)
            if tolerance > 0:
                progress = r < PROGRESS * p.best or e0 < PROGRESS * p.best_energy
                p.flat = 0 if progress else p.flat + 1
                p.best, p.best_energy = min(p.best, r), min(p.best_energy, e0)
                if p.flat >= FLAT_ITERATIONS:
                    if p.boost == 1.0 and not p.soft and r < FLOOR_NEAR * tolerance:
                        p.boost, p.flat = FLOOR_BOOST, 0  # the penalty's floor: stiffer
                        continue
                    break  # the energy's floor: more iterations will not reach it
            if self.damping > GEOMETRIC_DAMPING:
                self.model.links.add_geometric_stiffness(x, weights[0][0], pat.slots[0],
                                                         pat.data)
            diag = pat.data[pat.diag_slot]
            scale = float(diag.mean()) if diag.size else 1.0
            undamped = pat.data[pat.metric_slot]
            accepted = False
            for _attempt in range(MAX_FACTORISATIONS):
                damping = self.damping
                pat.data[pat.metric_slot] = undamped + damping * scale * pat.metric
                h = csc_matrix((pat.data, pat.indices, pat.indptr),
                               shape=(self.n_dof, self.n_dof))
                step, solve = self._solve(h, -pat.grad)
                trial = x.copy()
                trial[free] += step.reshape(-1, 3)
                e1 = self.energy(trial, control, weights)
                if e1 <= e0:
                    if tail:
                        trial, e1 = self._less_strained(x, trial, e0, e1, solve, control, weights)
                    x[:] = trial
                    self.damping = max(self.damping / DAMPING_DOWN, DAMPING_MIN)
                    accepted = True
                    break
                self.damping = min(self.damping * DAMPING_UP, DAMPING_MAX)
                # rejected: its geodesic correction before a new factorisation (the
                # damping goes up either way, as for any rejected step)
                correction = solve(self._second_order(x, trial, weights))
                if not np.linalg.norm(correction) <= CORRECTION_MAX * np.linalg.norm(step):
                    continue
                trial[free] -= correction.reshape(-1, 3)
                e1 = self.energy(trial, control, weights)
                # the model's predicted gain of the step, 0.5 (-g.s + damping s.D.s)
                predicted = 0.5 * (float(-pat.grad @ step) + damping * scale
                                   * float(step @ (pat.metric_matrix @ step)))
                if e0 - e1 >= ACCEPT_RATIO * predicted:
                    x[:] = trial
                    accepted = True
                    break
            # at the penalty's floor Gauss-Newton cannot lower the energy any more; the
            # hard sweeps still lower the strain, so they run either way (within
            # POLISH_GIVE_BACK of the step's gain)
            if tail:
                unpolished, r_unpolished = x.copy(), residual(self, x, control)
            self._polish(x, POLISH_SWEEPS if accepted else STALLED_SWEEPS)
            if tail and residual(self, x, control) > r_unpolished:
                x[:] = unpolished
            if accepted and self.energy(x, control, weights) \
                    > e1 + POLISH_GIVE_BACK * (e0 - e1):
                x[:] = trial
            done += 1
            if in_solve and accepted:
                self._finish(x, control, tolerance)
        return done

    def _finish(self, x: np.ndarray, control: Control, tolerance: float) -> None:
        """Within FINISH_NEAR of the tolerance, up to FINISH_SWEEPS hard stretch sweeps,
        kept only if they reach it (the residual measured every FINISH_CHUNK sweeps)."""
        r = residual(self, x, control)
        if not tolerance <= r < FINISH_NEAR * tolerance:
            return
        start = x.copy()
        chunks = FINISH_SWEEPS // FINISH_CHUNK
        for done in range(1, chunks + 1):
            self._polish(x, FINISH_CHUNK)
            after = residual(self, x, control)
            if after < tolerance:
                return
            # the chunks left, at this chunk's ratio, do not reach it: their ratios only
            # grow (the 10k square's solve to 1e-5 tried six times, each one 100 sweeps,
            # 50 ms, 0.93-0.99 a chunk after the first)
            if not after < r or (chunks - done) * np.log(after / r) > np.log(tolerance / after):
                break
            r = after
        x[:] = start

    def _less_strained(self, x: np.ndarray, trial: np.ndarray, e0: float, e1: float, solve,
                       control: Control, weights: list) -> tuple[np.ndarray, float]:
        """(position, energy): an accepted step's ``trial``, or its geodesic correction
        where that lowers the strain and keeps the energy below ``e0`` (TAIL_NEAR)."""
        corrected = trial.copy()
        corrected[self.dof >= 0] -= solve(self._second_order(x, trial, weights)).reshape(-1, 3)
        if residual(self, corrected, control) < residual(self, trial, control):
            e2 = self.energy(corrected, control, weights)
            if e2 <= e0:
                return corrected, e2
        return trial, e1

    def _second_order(self, x: np.ndarray, trial: np.ndarray, weights: list) -> np.ndarray:
        """J^T W r2 of the links at x, r2 what the step to ``trial`` changes in their
        lengths beyond the linear: -H^-1 of it is the step's geodesic correction."""
        out = np.zeros(self.n_dof)
        self.model.links.second_order(x, trial - x, weights[0][0], self.dof, out)
        return out

    def _solve(self, h: csc_matrix, b: np.ndarray):
        """(h^-1 b, the solve of this factorisation for other right-hand sides)."""
        pat = self.pattern
        if pat.cholesky is None:
            pat.cholesky = SparseCholesky(pat.indptr, pat.indices, self.n_dof, block=3,
                                          node_keys=pat.node_keys)
        self.work_operations += pat.cholesky.path_operations
        self.work_entries += pat.cholesky.path_entries
        try:
            pat.cholesky.factor(pat.data)
            solve = pat.cholesky.solve
        except NotPositiveDefinite:
            solve = symmetric_lu(h).solve  # LU takes an indefinite matrix
        return solve(b), solve

    def _polish(self, x: np.ndarray, sweeps: int) -> None:
        self._polish_links.project(x, self.inv_mass, self._edge_lam,
                                   np.zeros(len(self._polish_links)), sweeps)

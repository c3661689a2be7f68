"""Projective dynamics on a prefactored matrix, Anderson-accelerated: the cheap global phase.

A step: every link is projected on its constraint set (local step, numba) and the
positions that fit the projections best in least squares come from one
back-substitution with a fixed matrix M (global step).  M is the graph Laplacian of
the stretch links plus the rows of linear kinds (glue, the isometric energy): it
depends only on the grab set and the row scales, so it is factored once per Control
version (16 ms at 10k vertices in SuperLU) and a step costs about 2 ms at 10k.  The
step is written as x <- x + M^-1 f, f = -grad E_PD(x) in the free rows (the
projections' pull w (p - d) on each link, the rows' gradients, -Q x of the linear
rows): in exact arithmetic the same as solving for the positions, but its fixed point
is E_PD's stationary point whatever the solve's rounding, so that the factor can be
kept in single precision (factor.py; solving for the positions with it, PD stalled at
strain 1-2e-4 on the 1k and 10k relax, against 6e-6 to 9e-6).  Bend links and
non-linear row kinds (creases) have no part in M, which is a descent step while M
dominates their Hessian (bend weight 1e-3 << 1).  For the creases M gains their Gram
(the trace of their Gauss-Newton blocks), remade every GRAM_FRAMES frames, so that a
fold can be weighted as stiff as stretch and still converge (GRADIENT_ROW_WEIGHT).
These steps move the whole sheet at once -- the global error local sweeps cannot
remove -- and follow large rotations exactly, but converge only linearly; Anderson
acceleration (Peng et al. 2018, "Anderson acceleration for geometry optimization and
physics simulation") mixes the last ``anderson_depth`` steps and is kept only when it
lowers the PD energy, else the plain step is taken, halved while it raises the energy
(so the PD energy never rises).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from paperpbd.constraints.links import extrapolated_projections
from paperpbd.model import Model
from paperpbd.solvers import factor, kernels
from paperpbd.solvers.base import Solver, row_target, row_weights
from paperpbd.solvers.factor import Factor
from paperpbd.state import Control, State

#: weight of bend links relative to stretch links in the PD energy: small, so that the
#: gradient step with the stretch-only matrix stays a descent step (M >= L / 2)
PD_BEND_WEIGHT = 1e-3
#: An edge's PD weight is (mean edge / its rest length) ** PD_LENGTH_POWER (an edge
#: shorter than the mean: PD_SHORT_LENGTH_POWER where that applies, below).  With one
#: weight for every edge PD left its max strain on the short edges of irregular meshes
#: (a strain is a length error over a short length); springs of one material (power 1,
#: k = EA / L) hold them, but soften a regular grid's diagonals, which then gave way
#: next to a point grab.  Measured (auto, 40 frames of bench/cases.py's drags at 30
#: steps a frame: worst frame / frames above 1e-3; jittered strips of 10k vertices,
#: jitter seeds 1-3; the regular 10k point drag at 100, 120 and 140 frames a half turn;
#: assets/scenes/rect10k_drag.json at 16-24 frames: mean final strain; the jittered
#: square's relax to 1e-3):
#:
#:   power  jittered point drag  jittered edge drag  regular point drag  rect10k  relax
#:   0      4.0-5.4e-3 / 5-8     4.8-5.2e-3 / 5-7    1.9-2.5e-3 / 1-2    7.0e-3   14.8 s
#:   0.5    2.3-3.1e-3 / 2-3     2.9-3.4e-3 / 3-4    1.8-2.1e-3 / 1-2    5.2e-3    5.5 s
#:   1      2.2-2.3e-3 / 2       2.1-2.4e-3 / 2      1.4-2.0e-3 / 1-2    1.06e-2   2.9 s
#:
#: (the regular edge drag's median frame to 1e-3: 7-9 ms at 0 and 0.5, 10-13 ms at 1)
PD_LENGTH_POWER = 0.5
#: ... and edges shorter than the mean, on a sheet bent by the paper's bend links,
#: (mean edge / its rest length) ** PD_SHORT_LENGTH_POWER: a frame ends once every edge's
#: strain is under the tolerance, and after the prediction the edges over it were the
#: short ones (0.3-0.5 of the mean on the 10k point drag), which PD then took 8 steps
#: a frame at the median to shorten (springs of one material, k = EA / L, hold them:
#: on the quick run's mesh, 120 frames, the median frame 11 -> 8 steps, the mean 14.3
#: -> 11.7).
#: The drags of bench/meshes.py (1000 iterations to 1e-3 a frame, 120 frames, meshes
#: of seeds 20261215, 0, 1, 2), PD steps over all frames, short edges at power 0.5
#: against 1: point drag 1712 / 2088 / 1556 / 1947 against 1403 / 1145 / 1448 / 1322
#: (worst angle between faces 42 / 45 / 36 / 44 against 42 / 29 / 31 / 35 degrees);
#: jittered edge drag 963 / 828 / 873 / 1014 against 707 / 717 / 674 / 780 (42 / 47 /
#: 43 / 52 against 30 / 58 / 38 / 44 degrees).  Other powers on the point drag's four
#: meshes: 1.25 1559 / 1592 / 1305 / 1900, 1.5 1007 / 1044 / 1174 / 1201, 2 1160 / 1450 /
#: 1508 / 1064 (the counts move by a fifth from one power or mesh to the next, none
#: best on all); the longer edges at 0.25 or 0.75 (short ones at 1): 1226 / 1912 / 1470
#: / 1368 and 1363 / 1271 / 1797 / 1285.  Solves (10k, bench relax): the jittered square
#: to 1e-3 247 steps (6 of them Gauss-Newton's after PD stalled at 1.13e-3, 10
#: factorisations) against 215, PD's alone (1.86 against 0.56 s, back to back with
#: the machine slow); the regular one to 1e-5 206 (6) against 277 (8).  Not with the
#: isometric energy: there PD's frames stalled against it near 1e-3 (ENERGY_ROW_WEIGHT)
#: and were handed over to patches, the point drag's four meshes 1081 / 881 / 662 / 583
#: against 3283 / 1095 / 382 / 10200 PD steps, the last folded 146 degrees.
#: Power 1.5 since 2026-12-24 at night, once a slowing PD kept a solve it finishes for
#: less than Gauss-Newton's work (hybrid.py GN_WORTH): before, the jittered square's
#: solve(1e-3) at 1.5 went to Gauss-Newton (227 steps, 1.63 s).  Power 1 against 1.5,
#: the same code otherwise: the point drag on the four meshes 5711 against 4839 PD
#: steps (worst angles 43 / 30 / 36 / 35 against 41 / 34 / 29 / 33 degrees), on twelve
#: (seeds 20261215, 0-10) 17087 against 15576, 9 of them fewer, the median of the
#: median frames 7 against 6 steps; the jittered edge drag's four meshes 13.6 against
#: 9.4 s in all (PD / Gauss-Newton steps 3049 / 47 against 3176 / 24, worst angles 30 /
#: 52 / 30 / 44 against 32 / 38 / 29 / 31); the solves of bench relax at 10k: the
#: jittered square to 1e-3 390 against 219 PD steps, the regular one to 1e-3 65
#: against 77 and to 1e-5 267 (7 Gauss-Newton, 8 factorisations, 1.85 s) against 324
#: (5, 5, 1.73 s); seven jittered squares' solve(1e-3) (seeds 0-5 and the regular one)
#: 1356 PD steps with one hand-over (11 Gauss-Newton steps, 6.0 s in all) against 1620
#: with none (2.7 s)
PD_SHORT_LENGTH_POWER = 1.5
#: PD weight of boundary edges against interior ones.  A boundary edge has one
#: triangle to hold it, and the PD steps leave it the most stretched (the max
#: strain sat on the strip's long edges); weight 3 evens that out (measured, 10k
#: vertices: drag at 10 steps a frame, median frame strain 2.0e-3 -> 1.25e-3;
#: relax to 1e-4 in 0.72 s instead of 1.31 s; weight 10 helped the drag more and
#: slowed the relax)
PD_BOUNDARY_WEIGHT = 3.0
#: PD weight of the edges about a point grab: 1 + R / d at rest distance d from it, R =
#: POINT_GRAB_WEIGHT * h (h: the mean edge length; or more, POINT_GRAB_REACH).  A point
#: pulls the sheet through the few edges around it: in a membrane the stress falls off
#: as 1 / d, so with uniform weights PD's max strain sat on the grabbed vertex's own
#: edges and the sheet folded there.  Measured (auto, Simulator defaults: 30 steps,
#: 1e-4), 10k jittered strip point drag, 40 frames: worst frame 5.0e-2 -> 3.5e-3, final
#: max dihedral 91 -> 16 degrees; assets/scenes/rect10k_drag60.json: final strain 2.1e-3
#: -> 1.4e-3.  A cut-off weight, max(1, 10 h / d), folded that scene at the cut-off ring
#: (154 degrees, 9.5 h from the grab); 3 helped less (8.6e-3), 20 folded more (93
#: against 64 degrees)
POINT_GRAB_WEIGHT = 10.0
#: ... R is at least POINT_GRAB_REACH of the sheet's size (its bounding box's diagonal):
#: the stress about a point falls off with distance on the sheet, not in edges, and with
#: 10 h alone a finer mesh held less of it (R = 10 h is 0.054 of the size on the
#: benchmark's 10k strip, which this leaves as it was, 0.017 at 100k).  The point drag
#: of bench/meshes.py (120 frames to 1e-3) on jittered strips of 30k, 50k and 100k
#: vertices (seeds 20261215, 0, 1 / 20261215, 0 / 20261215, 0), R = 10 h against 0.05
#: of the size (16 h, 21 h, 29 h): PD steps 1618 / 2655 / 1752 against 1451 / 1599 /
#: 1772; 3148 / 2105 against 1687 / 2443; 3129 / 6140 against 2431 / 2333 (-20%, -21%,
#: -49%); frames over 1e-3: 3 of the last mesh's against none; the worst angles between
#: faces 46-48 / 38 against 34-47, 32-49 against 38-53, 34-45 against 30-44 degrees;
#: the median frames within the machine's noise.  Its isometric twin at 30k (seeds
#: 20261215, 0): 1054 / 869 PD and 12 / 3 Gauss-Newton steps against 1040 / 976 and
#: 5 / 3.  A larger reach on the 10k strip (its four meshes, seeds 20261215, 0, 1, 2): 0.08 and
#: 0.12 of the size took 5071 and 5497 PD steps against 4283, worst angles 38-49 and
#: 31-47 against 31-44 degrees
POINT_GRAB_REACH = 0.05
#: PD weight of the rows of a linear kind (glue) in the matrix: a stretch link's
LINEAR_ROW_WEIGHT = 1.0
#: PD weight cap of a linear energy kind (isometric bending, whose rows are no
#: constraint), relative to the mean squared rest edge h^2.  PD weighs bending against
#: its unit stretch, the paper's energy against a stretch 1e7 stiffer; next to a point
#: grab the sheet bends over a few edges, where PD's minimum trades strain ~ w / h^2
#: for the bending, and PD stalled above 1e-3.  The 10k point drag at fe3fe50 (bench
#: point-drag-isometric's sheet, all 120 frames to 1e-3, auto; PD steps in all, time
#: in all, final max dihedral): weight 1.24e-7 (80 g/m2, w / h^2 = 3.9e-3, under the
#: cap) 1072 steps, 11.7 s, 8 degrees; weight 1e-6 (w / h^2 = 3.2e-2) uncapped 14492
#: steps, 202 s (median frame 461 ms), 10 degrees, capped (1.58e-7) 1476 steps, 15.5 s,
#: 11 degrees.  PD then bends such a sheet more easily than the paper's energy does;
#: Gauss-Newton (a solve, small sheets) has the real weight
ENERGY_ROW_WEIGHT = 5e-3
#: PD weight cap of non-linear rows (creases), which enter as gradient terms, with
#: their Gram (below) in the matrix.  PD's minimum trades them against stretch at this
#: ratio, where the paper's energy holds stretch 1e4 times stiffer (newton.py), so a
#: fold whose targets cannot all be met (a rigid-origami vertex folded one crease group
#: at a time) stretches the more, the higher it is.  The 40 fold frames of a 4.2k-
#: vertex pop-up card (gallery popup_card_fold.json at spacing 3.5) and the 48 of a
#: 2.0k-vertex waterbomb (waterbomb_fold.json at spacing 6; its rounds pass through
#: such targets), 30 PD steps a frame, worst frame strain / crease error:
#:
#:   cap 0.1, no Gram     card 5.0e-3 / 4.1 deg    waterbomb 8.3e-3 / 10.2 deg
#:   cap 1, Gram          card 2.2e-3 / 0.36 deg   waterbomb 1.6e-2 / 8.4 deg
#:   cap 3, Gram          card 1.0e-3 / 0.05 deg   waterbomb 3.0e-2 / 6.8 deg
#:   cap 10, Gram         card 8.6e-4 / 0.01 deg   waterbomb 5.0e-2 / 4.7 deg
#:
#: (without the Gram, cap 1 took the card to strain 3.6e-2, cap 0.01 lagged 0.18 rad)
GRADIENT_ROW_WEIGHT = 1.0
#: a frame that ends stretched more than NOT_PAPER scales the PD weight of the folds (the
#: gradient rows of finite weight; hard ones, the faces ``flat_faces`` holds flat, keep
#: GRADIENT_ROW_WEIGHT) by FOLD_SOFTEN, down to FOLD_SCALE_MIN; one that ends below
#: NOT_PAPER * FOLD_SOFTEN takes a step back.  A fold whose targets no folded state
#: meets (Origami Simulator's SVGs at one fraction) has PD's minimum trade the folds'
#: error against stretch at the weights' ratio: miura-ori.svg's 20 frames to 0.5 with
#: flat faces stretched to 0.27 (brochurefold 0.28), frame after frame; lower weights
#: from the start lag the folds that can be met (a 4.2k pop-up card at 1e-2: 8-16
#: degrees behind its targets against 0.01-0.1)
NOT_PAPER = 1e-2
FOLD_SOFTEN = 0.1
FOLD_SCALE_MIN = 1e-3
#: the gradient rows' Gram is remade every GRAM_FRAMES frames: it follows the fold
#: angles, slowly (the card at cap 10: remade every frame 8.0e-4 and 0.23 s a frame,
#: every 4th 8.6e-4 and 0.17 s, every 8th 1.3e-3; made once, flat, 6.0e-3)
GRAM_FRAMES = 4
#: halvings of a plain step that raised the PD energy before it is given up
PLAIN_BACKTRACKS = 8
#: past steps Anderson acceleration mixes (Peng et al. use 5)
ANDERSON_DEPTH = 5
#: the default budget of a frame that is PD's (hybrid's ``frame_budget``: a sheet above
#: its GN_MAX_VERTICES with no folds): up to PD_FRAME_ITERATIONS steps to the
#: interactive target PD_FRAME_TOLERANCE, every frame paper.  PD reaches
#: base.FRAME_TOLERANCE (1e-4) in no budget a frame can afford, so at 30 iterations to
#: 1e-4 every frame ran its 30 steps and some ended above 1e-3.  The quick benchmark's
#: 10k drags (python bench/docs.py --only bench at bd9351f, first 40 frames), 30 to 1e-4
#: against 1000 to 1e-3: the edge drag 25.3 against 4.0 ms median (2 frames over 1e-3
#: against none), the point drag 60.6 against 22.3 ms (2 against none), its isometric
#: twin 89.8 against 12.4 ms (1 against none); the slowest frame, where the strip first
#: buckles, 77-153 against 370-790 ms.  The bundled paper_loop.json (2991 vertices):
#: 2.51 against 2.55 s, 13 frames over 1e-3 (worst 1.12e-3) against none, final angle
#: between faces 26 against 17 degrees.  Not on a sheet with folds (non-linear rows, the
#: creases): a fold's targets may have no folded state (a crease pattern at one
#: fraction), and such frames ran their 1000 iterations (hypar.svg: another branch, no
#: saddle; the map-fold vertex at 1146 vertices 1.5 s a frame)
PD_FRAME_ITERATIONS, PD_FRAME_TOLERANCE = 1000, 1e-3
#: a rejected Anderson candidate restarts the history in a frame (Peng et al.), not in
#: a solve (``is_solve``): a call asking more iterations than a frame's budget
#: (PD_FRAME_ITERATIONS) or a tolerance below SOLVE_TOLERANCE -- in the hybrid solver,
#: a solve PD finishes itself (not one below SOLVE_TOLERANCE where Gauss-Newton may
#: take over: hybrid.py).
#: On the jittered square compressed by 20% (bench relax-irregular, 10k) 79% of the
#: candidates were rejected, so that the history never grew past one step: PD to 1e-3
#: took 1419 steps, 3.3 s; kept, 254 steps, 0.55 s, with 30 rejections.  In frames
#: the restart stays: the 10k point drag on four meshes (bench/meshes.py, 120 frames)
#: had median frames of 18.0-24.7 ms with it and 18.7-26.9 ms without, the jittered
#: edge drag 11.5-13.2 against 11.9-17.4 ms; only the regular edge drag was faster
#: without (the quick run's 40 frames: 3.7 against 1.9 ms; its point drag 14.7
#: against 23.8 ms).
#: The mixing's least squares are in M's metric in frames (kernels.anderson_mix),
#: Euclidean in solves.  M's metric in frames took the point drags' slow frames down
#: (bench/meshes.py, 120 frames, PD steps a frame p90 / max, Euclidean against M): the
#: 10k disk with a hole 39 / 281 -> 24 / 62, the star 41 / 243 -> 23 / 113, the
#: jittered strip 17 / 109 -> 15 / 193, the medians the same (12, 13 -> 12.5, 6); in
#: solves it took more steps: the jittered square's solve(1e-3) 233 -> 271 (1089
#: vertices: 195 -> 228; with the restart 302), and where PD leads Gauss-Newton in
#: (restarting) the jumps of bench/large_solve.py 402 (42) -> 614 (48) and 264 (44)
#: -> 646 (66) steps (Gauss-Newton's), 10.0 -> 11.3 and 17.8 -> 28.5 s
SOLVE_TOLERANCE = 1e-4
#: weight of the proximal term of the global step, relative to the mean degree
PROXIMAL = 1e-8
#: predict() extrapolates only frames in which no link turned more than this (rad)
PREDICT_MAX_TURN = 0.5
#: ... and whose grabbed move is within 60 degrees of the last frame's
PREDICT_MIN_COSINE = 0.5
#: ... continuing at most twice the last frame's motion
PREDICT_MAX_ALPHA = 2.0


@dataclass
class LocalStep:
    """The local step's results at one iterate."""

    energy: float  # PD energy
    force: np.ndarray  # (F, 3) -grad of the PD energy in the free rows: M^-1 of it is the step
    strain: float  # max edge strain


class ProjectiveDynamics(Solver):
    """Anderson-accelerated PD steps (the phase ``hybrid`` starts every frame with).

    Attributes:
        anderson_depth: how many past steps Anderson acceleration mixes (0: plain PD).
        steps: PD steps run so far (for the benchmark).
    """

    name = "pd"

    def __init__(self, model: Model):
        super().__init__(model)
        self.anderson_depth = ANDERSON_DEPTH
        self.steps = 0
        self.work_entries = 0  # entries of the factor and links the steps touched (hybrid)
        links = model.links
        w = np.where(links.is_bend, PD_BEND_WEIGHT, 1.0)
        w[: links.n_edges][self._boundary_edge_mask()] = PD_BOUNDARY_WEIGHT
        length = self.sheet.edge_rest_length
        ratio = length.mean() / length
        short = PD_LENGTH_POWER if model.has_energy_rows else PD_SHORT_LENGTH_POWER
        w[: links.n_edges] *= np.where(ratio > 1.0, ratio ** short, ratio ** PD_LENGTH_POWER)
        self._base_weight = np.ascontiguousarray(w)
        self.link_weight = self._base_weight
        self._matrix = self._factor = None
        self._sheet_order = None  # the sheet's nested dissection (_free_order)
        self.capped_rows = False
        self._gradient_rows, self._row_gram, self._frames_since_gram = [], None, 0
        self._gradient_base = []
        self.fold_scale = 1.0  # the folds' PD weight factor (NOT_PAPER)
        self._d_g = None
        self._prev_end = self._end = None
        self.point_grabs = np.zeros(0, np.int64)  # the grab set's (rebuild)

    def _boundary_edge_mask(self) -> np.ndarray:
        """(E,) bool: the mesh edges on the sheet's boundary (one triangle only)."""
        return self.sheet.edge_triangles[:, 1] < 0

    def _point_grabs(self, grabbed: np.ndarray) -> np.ndarray:
        """The grabbed vertices with no grabbed neighbour: points that pull the sheet."""
        e = self.sheet.edges
        held = np.zeros(self.model.n_vertices, bool)
        held[grabbed] = True
        touching = np.zeros(self.model.n_vertices, bool)
        both = held[e[:, 0]] & held[e[:, 1]]
        touching[e[both].ravel()] = True
        return np.flatnonzero(held & ~touching)

    def _grab_weight(self, points: np.ndarray) -> np.ndarray:
        """(E,) PD weight factor of each edge for this grab set: 1 + R / d, d the rest
        distance from the edge's midpoint to the nearest point grab (``points``), R the
        larger of POINT_GRAB_WEIGHT mean edges and POINT_GRAB_REACH of the sheet's size."""
        e = self.sheet.edges
        if points.size == 0:
            return np.ones(self.sheet.n_edges)
        rest = self.sheet.rest
        d, _ = cKDTree(rest[points]).query(0.5 * (rest[e[:, 0]] + rest[e[:, 1]]))
        h = float(self.sheet.edge_rest_length.mean())
        reach = max(POINT_GRAB_WEIGHT * h, POINT_GRAB_REACH * self.sheet.size)
        return 1.0 + reach / np.maximum(d, 0.1 * h)

    # ------------------------------------------------------------------ factorisation

    def rebuild(self, control: Control) -> None:
        n = self.model.n_vertices
        free = self.inv_mass > 0
        self.free_index = np.flatnonzero(free)
        self._grabbed = np.asarray(control.grabbed, dtype=np.int64)
        self._prev_end = self._end = None  # frame ends, for predict()
        self.row = -np.ones(n, np.int64)
        self.row[free] = np.arange(int(free.sum()))
        self.link_weight = self._base_weight.copy()
        self.point_grabs = self._point_grabs(self._grabbed)
        self.link_weight[: self.sheet.n_edges] *= self._grab_weight(self.point_grabs)
        e = self.sheet.edges
        i, j = e[:, 0], e[:, 1]
        one = self.link_weight[: len(e)]
        parts = [sp.coo_matrix((np.r_[one, one, -one, -one],
                                (np.r_[i, j, i, j], np.r_[i, j, j, i])), shape=(n, n))]
        self._gradient_base, self._linear_rows = [], []
        # rows weighted less here than in the paper's energy: PD's minimum is not its
        self.capped_rows = False
        h2 = float(np.mean(self.sheet.edge_rest_length ** 2)) if len(e) else 1.0
        for kind in self.model.rows:
            w = row_weights(kind, control, LINEAR_ROW_WEIGHT)
            if kind.linear:
                w = np.minimum(w, LINEAR_ROW_WEIGHT)
                if kind.energy_only:
                    cap = ENERGY_ROW_WEIGHT * h2
                    self.capped_rows = self.capped_rows or bool((w > cap).any())
                    w = np.minimum(w, cap)
                parts.append(_linear_rows_matrix(kind, w, n))
                self._linear_rows.append((kind, w))
            else:
                self._gradient_base.append((kind, np.minimum(w, GRADIENT_ROW_WEIGHT)))
                self.capped_rows = self.capped_rows or bool((w > GRADIENT_ROW_WEIGHT).any())
        self._scale_folds()
        lap = sum(parts[1:], parts[0]).tocsr()
        self._matrix = self._factor = None
        if free.any():
            # a piece with no grabbed vertex leaves the Laplacian singular (it may
            # translate freely): a proximal term eps |x - x_k|^2 pins that mode to the
            # current position without moving the fixed points of the step
            a = lap[free][:, free].tocsc()
            prox = PROXIMAL * float(a.diagonal().mean())
            a = (a + prox * sp.identity(a.shape[0], format="csc")).tocsc()
            self._base_matrix = self._matrix = a
        self._row_gram = None
        self._frames_since_gram = 0
        self._gram_slots = [self._row_slots(kind) for kind, _ in self._gradient_rows]
        self.begin_frame()

    def _scale_folds(self) -> None:
        """The gradient rows' PD weights: their base (capped at GRADIENT_ROW_WEIGHT), the
        folds' (finite weight) times fold_scale."""
        self._gradient_rows = [(kind, np.where(np.isinf(kind.weight), w, self.fold_scale * w))
                               for kind, w in self._gradient_base]

    @property
    def has_folds(self) -> bool:
        """Gradient rows of finite weight (folds) whose PD weight ``end_frame`` scales."""
        return any(np.isfinite(kind.weight).any() for kind, _ in self._gradient_base)

    def end_frame(self, strain: float) -> None:
        """A frame ended at max edge strain ``strain``: the folds' PD weight follows it
        (NOT_PAPER); their Gram is remade at the next step."""
        if not self.has_folds:
            return
        scale = self.fold_scale
        if strain > NOT_PAPER:
            scale = max(scale * FOLD_SOFTEN, FOLD_SCALE_MIN)
        elif strain < NOT_PAPER * FOLD_SOFTEN:
            scale = min(scale / FOLD_SOFTEN, 1.0)
        if scale != self.fold_scale:
            self.fold_scale = scale
            self._scale_folds()
            self._row_gram = None
            self.local = None

    def _count_step(self) -> None:
        """One more step, and what it touched: its factor's entries (on the split solve's
        critical path) and the links."""
        self.steps += 1
        self.work_entries += self._factor.path_nnz + len(self.model.links)

    @property
    def nothing_free(self) -> bool:
        """Every vertex is grabbed (or the grab set is not built yet): no PD step."""
        return self._matrix is None

    @property
    def _lu(self) -> Factor:
        """The factorisation of PD's matrix, made at its first use: a solve that goes
        to Gauss-Newton first (a shaped sheet, to 1e-6) never needs it (3-5 ms at 1.3k
        vertices, 16 ms at 10k)."""
        if self._factor is None:
            self._factor = Factor(self._matrix, self._free_order())
        return self._factor

    def _free_order(self) -> np.ndarray | None:
        """Where Factor orders by nested dissection (SPLIT_FROM free vertices, two
        threads, METIS): the sheet's, made once on every vertex, in the free vertices'
        rows.  Every grab set and each refactorisation with the creases' Gram
        (GRAM_FRAMES) takes it, not METIS anew (0.48 s at 100k vertices): on the 100k
        point drag's strip, three grab sets after the first, each a vertex more,
        0.78-0.81 -> 0.35-0.43 s a factorisation; the factor 3.198M entries against
        METIS's own 3.197M, a solve as fast.  Else None."""
        if not factor.splits(len(self.free_index)):
            return None
        if self._sheet_order is None:
            self._sheet_order = factor.nested_dissection(_sheet_pattern(self.model))
            if self._sheet_order is None:  # no METIS
                return None
        rows = self.row[self._sheet_order]
        return rows[rows >= 0]

    def _row_slots(self, kind) -> np.ndarray:
        """(K, A, A, 3, 3) slots of a kind's own Gauss-Newton blocks, one entry each;
        -1 where a block touches a grabbed vertex."""
        k, a = kind.verts.shape
        slots = np.arange(k * a * a * 9, dtype=np.int64).reshape(k, a, a, 3, 3)
        free = self.row[kind.verts] >= 0
        slots[~(free[:, :, None] & free[:, None, :])] = -1
        return slots

    def _refresh_gram(self, x: np.ndarray, control: Control) -> None:
        """M + G at x, G the scalar Gram sum_rows w g_a . g_b of the gradient rows (the
        trace of their Gauss-Newton blocks; the step solves for the force, so its fixed
        point is the same): M then dominates their Hessian, and their weight need not
        be capped low."""
        nf = len(self.free_index)
        dof = np.where(self.row >= 0, 3 * self.row, -1).astype(np.int64)
        parts = []
        for (kind, w), slots in zip(self._gradient_rows, self._gram_slots, strict=True):
            k, a = kind.verts.shape
            data = np.zeros(k * a * a * 9)
            kind.assemble(x, w, dof, slots, data, np.zeros(3 * nf), row_target(kind, control))
            blocks = data.reshape(k, a, a, 3, 3)
            trace = blocks[..., 0, 0] + blocks[..., 1, 1] + blocks[..., 2, 2]
            r = self.row[kind.verts]
            ri = np.broadcast_to(r[:, :, None], trace.shape)
            ci = np.broadcast_to(r[:, None, :], trace.shape)
            ok = (ri >= 0) & (ci >= 0)
            parts.append(sp.coo_matrix((trace[ok], (ri[ok], ci[ok])), shape=(nf, nf)))
        self._row_gram = sum(parts[1:], parts[0]).tocsr()
        self._matrix, self._factor = (self._base_matrix + self._row_gram).tocsc(), None
        self.reset_anderson()

    def begin_frame(self) -> None:
        self.reset_anderson()
        self.local = None  # LocalStep of the current iterate, when known
        self._frames_since_gram += 1

    def reset_anderson(self) -> None:
        """Empty history; the work arrays are (re)made when the depth or size changed."""
        n, m = 3 * self.model.n_vertices, max(int(self.anderson_depth), 0)
        if self._d_g is None or self._d_g.shape != (m, n):
            self._d_g, self._d_f = np.zeros((m, n)), np.zeros((m, n))
            self._gram = np.zeros((m, m))
            self._last = np.zeros((3, n))
            self._g = np.zeros((self.model.n_vertices, 3))
            # the force in the free rows (step_free_rows); its grabbed rows, stale after a
            # new grab set, meet f = 0 there in every product of the mixing
            self._h = np.zeros((self.model.n_vertices, 3))
            self._cand = np.zeros((self.model.n_vertices, 3))
        self._anderson_state = np.zeros(3, np.int64)  # count, head, have_last

    # ------------------------------------------------------------------ steps

    def local_step(self, x: np.ndarray, control: Control) -> LocalStep:
        force = np.zeros((len(self.free_index), 3))
        energy, strain = self.model.links.pd_force(x, self.link_weight, self.row, force)
        for kind, w in self._gradient_rows:
            energy += kind.pd_force(x, w, self.row, force, row_target(kind, control))
        energy += self._linear_force(x, force)
        return LocalStep(float(energy), force, float(strain))

    def _linear_force(self, x: np.ndarray, force: np.ndarray) -> float:
        """force -= Q x in the free rows, Q the linear rows' Gram matrix (glue, the
        isometric energy: constant, in M too); returns their energy 0.5 x^T Q x."""
        return sum(kernels.linear_rows_force(kind.verts, kind.coef, w, x, self.row, force)
                   for kind, w in self._linear_rows)

    def pd_step(self, x: np.ndarray, control: Control) -> None:
        """One plain local-global step on x (N, 3), in place."""
        x[self.free_index] += self._lu.solve(self.local_step(x, control).force)
        self._count_step()

    def anderson_step(self, x: np.ndarray, control: Control, restart: bool = True,
                      frame: bool = True) -> None:
        """One Anderson-accelerated PD step on x, in place; the PD energy does not rise.
        ``restart``: a rejected candidate empties the history (in frames, not in solves:
        ``is_solve``).  ``frame``: the mixing is in M's metric, else Euclidean (a solve;
        SOLVE_TOLERANCE).

        The mixing runs in numba on flattened (N, 3) arrays (grabbed rows are fixed
        points of G, so they mix to themselves); at 10k vertices numpy's temporaries
        cost as much as the back-substitution."""
        if self._gradient_rows and (self._row_gram is None
                                    or self._frames_since_gram >= GRAM_FRAMES):
            self._frames_since_gram = 0
            self._refresh_gram(x, control)
            self.local = None
        if self.local is None:
            self.local = self.local_step(x, control)
        e_x = self.local.energy
        g, cand = self._g, self._cand
        # h = M f (the force), or f itself for the Euclidean metric
        kernels.step_free_rows(x, self._lu.solve(self.local.force), self.local.force,
                               self.free_index, g, self._h, frame)
        self._count_step()
        if kernels.anderson_mix(x.reshape(-1), g.reshape(-1), self._h.reshape(-1), self._last,
                                self._d_g, self._d_f, self._gram, self._anderson_state,
                                cand.reshape(-1)):
            local = self.local_step(cand, control)
            if np.isfinite(local.energy) and local.energy < e_x:
                x[:] = cand
                self.local = local
                return
            # rejected: in a frame, restart the history from the plain step.  (Kept in
            # every call, an earlier PD slowed the 100k relax to 1e-3 from 3.4 to 7.0 s
            # and one buckling drag frame at 100k to 22 s; clearing after 3 rejections
            # in a row stalled the 10k relax at 1.3e-5: full benchmark runs,
            # docs/benchmarks.md.)
            if restart:
                self._anderson_state[:2] = 0
        local = self.local_step(g, control)
        if not local.energy <= e_x:
            # the gradient terms overshoot where M does not dominate their Hessian
            # (creases on most edges: a 4.2k-vertex pop-up card with flat faces went
            # to strain 94 in its fold): halve the step until the energy does not rise
            self._anderson_state[:2] = 0
            step = g - x
            for _ in range(PLAIN_BACKTRACKS):
                step *= 0.5
                np.add(x, step, out=cand)
                local = self.local_step(cand, control)
                if local.energy <= e_x:
                    g = cand
                    break
            else:
                return  # no descent along the step: x stays (a stall, handed over)
        x[:] = g
        self.local = local

    def step(self, state: State, control: Control, iterations: int,
             tolerance: float = 0.0) -> int:
        """Up to ``iterations`` Anderson PD steps (PD alone, for tests and the bench)."""
        self.refresh(control)
        x = state.positions
        if self.nothing_free:
            return 0
        done = 0
        self.local = None
        restart = not is_solve(iterations, tolerance)
        while done < int(iterations):
            strain = self.local.strain if self.local is not None else np.inf
            if tolerance > 0 and strain < tolerance:
                break
            self.anderson_step(x, control, restart, frame=restart)
            done += 1
        self.mark_end(x)
        return done

    def mark_end(self, x: np.ndarray) -> None:
        self._end = x.copy()  # predict() extrapolates only from a state it left itself

    def mean_strain(self, x: np.ndarray) -> float:
        e = self.sheet.edges
        length = np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1)
        return float(np.mean(np.abs(length - self.sheet.edge_rest_length)
                             / self.sheet.edge_rest_length))

    # ------------------------------------------------------------------ warm start

    def predict(self, state: State, control: Control, held: np.ndarray) -> bool:
        """Continue the last frame's motion: every stretch link keeps turning as it
        turned over the last frame, and one global step (the PD matrix, grabbed vertices
        at ``held``) finds the positions that fit those turned links best.  Linear
        extrapolation of positions stretches links by the square of their turn angle
        (an edge turning 0.2 rad a frame: 2e-2); turned links keep their length, so the
        prediction carries the last frame's strain over, not more (measured on the
        benchmark's 10k drag: max strain 1e-3 after the prediction, against 6e-3 after
        ``follow_grabbed_moves``; median PD steps to 1e-3 a frame 1 against 11).

        The links continue ``alpha`` of their last turn, alpha = the length of this
        frame's grabbed move over the last frame's (1 for a steady drag); a frame with
        no move (a ``solve``) or one whose move turned away from the last by more than
        60 degrees gets no prediction.  Only when the positions are exactly where this
        solver left the last frame (nothing moved the sheet in between, e.g. a shaping
        step) and the grab set is unchanged."""
        prev = self.remember_start(state, control)
        return self.extrapolate(state.positions, prev, held)

    def remember_start(self, state: State, control: Control) -> np.ndarray | None:
        """Record the frame's start for the next prediction; returns the last frame's
        start when this frame starts exactly where this solver left the last one."""
        self.refresh(control)
        x = state.positions
        prev, self._prev_end = self._prev_end, x.copy()
        if (prev is None or self._end is None or self.nothing_free
                or not np.array_equal(x, self._end)):
            return None
        return prev

    def extrapolate(self, x: np.ndarray, prev: np.ndarray | None, held: np.ndarray) -> bool:
        """The prediction of ``predict`` from the last frame's start ``prev``, in place."""
        if prev is None:
            return False
        g = self._grabbed
        last = (x[g] - prev[g]).ravel()
        now = (held - x[g]).ravel()
        n_last, n_now = float(np.linalg.norm(last)), float(np.linalg.norm(now))
        if not (n_last > 1e-12 * self.sheet.size and n_now > 1e-12 * self.sheet.size):
            return False
        if not float(now @ last) > PREDICT_MIN_COSINE * n_last * n_now:
            return False  # the drag turned or reversed: the last motion says nothing
        alpha = min(n_now / n_last, PREDICT_MAX_ALPHA)
        y = x.copy()
        y[self._grabbed] = held
        force = np.zeros((len(self.free_index), 3))
        n_e = self.sheet.n_edges
        turn = extrapolated_projections(prev, x, y, self.sheet.edges,
                                        self.sheet.edge_rest_length, self.link_weight[:n_e],
                                        self.row, alpha, force)
        if not turn <= PREDICT_MAX_TURN:
            return False
        self._linear_force(y, force)
        y[self.free_index] += self._lu.solve(force)
        if not np.isfinite(y).all():
            return False
        x[:] = y
        return True

    def forget_motion(self) -> None:
        """The next frame gets no prediction (its start is no continuation)."""
        self._prev_end = self._end = None


def is_solve(iterations: int, tolerance: float) -> bool:
    """A call that asks more than a frame does (PD_FRAME_ITERATIONS, SOLVE_TOLERANCE)."""
    return int(iterations) > PD_FRAME_ITERATIONS or 0.0 < tolerance < SOLVE_TOLERANCE


def _sheet_pattern(model: Model) -> sp.coo_matrix:
    """(N, N) the pattern of PD's matrix with every vertex free, and of every row kind
    (the creases' Gram too), whatever their weights: the sheet's edges and each row's
    vertices coupled."""
    n = model.n_vertices
    e = model.sheet.edges
    i, j = [e[:, 0], np.arange(n)], [e[:, 1], np.arange(n)]
    for kind in model.rows:
        v = kind.verts
        i.append(np.repeat(v, v.shape[1], axis=1).ravel())
        j.append(np.tile(v, (1, v.shape[1])).ravel())
    i, j = np.concatenate(i), np.concatenate(j)
    return sp.coo_matrix((np.ones(2 * len(i)), (np.r_[i, j], np.r_[j, i])), shape=(n, n))


def _linear_rows_matrix(kind, weight: np.ndarray, n: int) -> sp.coo_matrix:
    """(N, N) sum_k w_k a_k a_k^T of a linear kind's coefficient rows (the same for
    each of x, y, z)."""
    a = kind.coef
    v = kind.verts
    ii = np.repeat(v, v.shape[1], axis=1).ravel()
    jj = np.tile(v, (1, v.shape[1])).ravel()
    vals = (weight[:, None, None] * a[:, :, None] * a[:, None, :]).ravel()
    return sp.coo_matrix((vals, (ii, jj)), shape=(n, n))

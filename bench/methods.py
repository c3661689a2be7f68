"""The methods side by side, behind one interface.

A method is prepared on a Problem with the drag run's per-frame budget and tolerance
(untimed: building the simulator or solver, factorising nothing yet unless the
method itself would do it at its first frame); ``set_targets(targets)`` tells it
where the grabbed vertices go this frame (untimed: the user's input), ``frame()``
runs one frame (timed by the runner), and ``positions()`` returns the (N, 3) result
(untimed).  ``relax(budget, tolerance)`` iterates the sheet in place, up to
``budget`` iterations, stopping early below ``tolerance`` where the method can.

- paperpbd methods (``gs``, ``newton``, ``hybrid``, ``pd``, ``auto``) through the public
  ``Simulator`` API only: a frame is ``Simulator.step()``, what ``run`` and the
  window execute; relax is ``Simulator.solve``;
- ``jacobi``: a plain numpy Jacobi position-based baseline (averaged corrections);
- ``scipy-lsq``: scipy.optimize.least_squares on the same residuals with a sparse
  Jacobian by finite differences (``jac_sparsity``), as a user would write the paper's
  least-squares step; one ``budget`` = ``max_nfev``;
- ``pypbd``: Jan Bender's PositionBasedDynamics (PyPI ``pypbd``), when installed.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from bench.cases import Problem

#: the stretch weight of scipy-lsq's residuals: newton's (solvers/newton.py), so that
#: both minimise the same energy; the fallback is its value when this was written
try:
    from paperpbd.solvers.newton import STRETCH_PENALTY
except ImportError:  # the solver internals moved; the value is what matters here
    STRETCH_PENALTY = 1e7
#: how to install pypbd, as README.md says it (tests/test_docs.py checks they agree)
PYPBD_INSTALL = 'pip install -e ".[bench]"'


class Method:
    name = "base"
    #: iteration budgets per frame in the drag case (quick run uses the first two)
    budgets: tuple[int, ...] = (10, 30, 100)
    #: relax: first chunk of iterations and growth factor of the chunks
    relax_chunk: int = 10
    relax_growth: float = 1.5
    #: relax: the first level in one call of this many iterations, as a user's
    #: ``solve(1e-3)`` is (0: chunks from the start)
    relax_first_call: int = 0
    #: sizes this method is run on (the scipy baseline cannot run 100k)
    sizes: tuple[str, ...] = ("1k", "10k", "100k")
    #: drag runs (iteration cap, tolerance) that stop each frame once max strain is
    #: below the tolerance: the time a method needs for the issue's 1e-3 every frame
    tolerance_runs: tuple[tuple[int, float], ...] = ()

    def prepare(self, problem: Problem, budget: int = 1, tolerance: float = 0.0) -> None:
        raise NotImplementedError

    def set_targets(self, targets: np.ndarray) -> None:
        """(G, 3) where the grabbed vertices go this frame (applied by ``frame``)."""
        self._targets = targets

    def frame(self) -> None:
        raise NotImplementedError

    def relax(self, budget: int, tolerance: float = 0.0) -> int | None:
        """Up to ``budget`` iterations towards ``tolerance``; the iterations run, where
        the method says (None: all of the budget)."""
        raise NotImplementedError

    def positions(self) -> np.ndarray:
        raise NotImplementedError


def simulator_defaults() -> tuple[int, float]:
    """The Simulator's own per-frame iterations and tolerance where its frames are
    Gauss-Newton's (what a scene without solver settings runs on a small sheet; on a
    large one, where auto's frames are PD's, it runs 1000 to 1e-3, the other tolerance
    run), read from the solvers so the bench follows them."""
    from paperpbd.solvers import base

    return base.FRAME_ITERATIONS, base.FRAME_TOLERANCE


class PaperpbdMethod(Method):
    """A paperpbd method through its public ``Simulator``: prepared as
    ``Simulator(sheet, method=..., bend_stiffness=k, iterations=budget,
    tolerance=tolerance, positions=start)`` with the problem's vertices grabbed (and
    its isometric bending kind as ``constraints``, where it has one);
    ``set_targets`` calls ``set_target`` for the vertices that move; a frame is one
    ``sim.step()`` -- the Simulator's warm start, held targets, solver iterations,
    all of it timed; relax is ``sim.solve(tolerance, max_iterations=budget)``.
    pypbd gets its own warm start (its inertial prediction), scipy and Jacobi start
    from the last frame."""

    def __init__(self, method: str):
        self.name = method
        if method == "newton":
            self.budgets = (1, 3, 10)
            self.relax_chunk, self.relax_growth = 1, 1.5
        elif method in ("hybrid", "auto", "pd"):  # a budget counts PD and GN steps alike
            self.budgets = (3, 10, 30)
            self.relax_chunk, self.relax_growth = 5, 1.5
            self.tolerance_runs = ((1000, 1e-3),)
        if method == "auto":  # and what a scene with no solver settings runs
            # and 1e-2 every frame: the peers' drag rows sit at 7e-2 to 13 (pypbd's 10
            # and 30 iterations, scipy's least squares), and the ratios are taken at
            # equal strain (report.drag_ratios: our fastest row at least as low)
            self.tolerance_runs = (simulator_defaults(), *self.tolerance_runs, (1000, 1e-2))
            # a short call is a frame to the hybrid solver (PD restarts its Anderson
            # history at a rejected step, and hands over to Gauss-Newton sooner), so
            # chunks of 5, 7, 11, ... steps were not the solve a user runs: the jittered
            # square's 10k relax never reached 1e-3 in the quick run's 0.75 s that way,
            # where one solve(1e-3) took 215 steps
            self.relax_first_call = 10_000

    def prepare(self, problem: Problem, budget: int = 1, tolerance: float = 0.0) -> None:
        from paperpbd.constraints.isometric import isometric_bending
        from paperpbd.simulator import Simulator

        self.p = problem
        bending = () if problem.isometric is None else \
            (isometric_bending(problem.sheet, problem.isometric),)
        self.sim = Simulator(problem.sheet, method=self.name,
                             bend_stiffness=problem.bend_stiffness, iterations=int(budget),
                             tolerance=float(tolerance), positions=problem.start,
                             constraints=bending)
        self.sim.grab(problem.grabbed)
        moving = (np.arange(len(problem.grabbed)) if problem.moving is None
                  else problem.moving)
        self.moving = [(int(problem.grabbed[k]), int(k)) for k in moving]

    def set_targets(self, targets: np.ndarray) -> None:
        for v, k in self.moving:
            self.sim.set_target(v, targets[k])

    def frame(self) -> None:
        self.sim.step()

    def relax(self, budget: int, tolerance: float = 0.0) -> int:
        return self.sim.solve(tolerance=tolerance, max_iterations=int(budget))

    def positions(self) -> np.ndarray:
        return self.sim.positions


class JacobiMethod(Method):
    """Plain numpy Jacobi PBD: every link's correction computed from the same positions,
    summed per vertex with bincount and divided by the vertex's link count (Jacobi
    averaging), relaxation OMEGA.  Bend links push only, scaled by k / (1 + k)."""

    name = "jacobi"
    OMEGA = 1.5

    def prepare(self, problem: Problem, budget: int = 1, tolerance: float = 0.0) -> None:
        s = problem.sheet
        self.p, self.budget = problem, budget
        self.x = problem.start.copy()
        self.i, self.j = s.links[:, 0], s.links[:, 1]
        self.rest = s.link_rest_length
        self.is_bend = s.link_is_bend
        k = problem.bend_stiffness
        self.weight = np.where(self.is_bend, k / (1.0 + k), 1.0)
        n = s.n_vertices
        w = np.ones(n)
        w[problem.grabbed] = 0.0
        self.w = w
        count = np.bincount(self.i, minlength=n) + np.bincount(self.j, minlength=n)
        self.scale = self.OMEGA * w / np.maximum(count, 1)
        self.n = n

    def _iterate(self, budget: int) -> None:
        x, i, j, n = self.x, self.i, self.j, self.n
        wi, wj = self.w[i], self.w[j]
        wsum = np.maximum(wi + wj, 1e-300)
        for _ in range(int(budget)):
            d = x[i] - x[j]
            length = np.sqrt((d * d).sum(1))
            c = length - self.rest
            c = np.where(self.is_bend, np.minimum(c, 0.0), c) * self.weight
            s = (c / (np.maximum(length, 1e-300) * wsum))[:, None] * d
            corr = np.empty((n, 3))
            for a in range(3):
                corr[:, a] = (np.bincount(j, s[:, a] * wj, minlength=n)
                              - np.bincount(i, s[:, a] * wi, minlength=n))
            x += corr * self.scale[:, None]

    def frame(self) -> None:
        self.x[self.p.grabbed] = self._targets
        self._iterate(self.budget)

    def relax(self, budget: int, tolerance: float = 0.0) -> None:
        self._iterate(budget)

    def positions(self) -> np.ndarray:
        return self.x


class ScipyLeastSquaresMethod(Method):
    """scipy.optimize.least_squares (trf, lsmr) on residuals sqrt(rho) C_edge and
    sqrt(k) min(C_bend, 0), free vertices only, Jacobian by finite differences with
    ``jac_sparsity``; a budget is ``max_nfev``.  Each frame is one least_squares call
    warm-started from the last frame."""

    name = "scipy-lsq"
    budgets = (2, 5, 20)
    relax_chunk, relax_growth = 2, 2.0
    sizes = ("1k", "10k")

    def prepare(self, problem: Problem, budget: int = 1, tolerance: float = 0.0) -> None:
        s = problem.sheet
        self.p, self.budget = problem, budget
        self.x = problem.start.copy()
        n = s.n_vertices
        free = np.ones(n, bool)
        free[problem.grabbed] = False
        self.free = free
        dof = -np.ones(n, np.int64)
        dof[free] = np.arange(int(free.sum()))
        k = problem.bend_stiffness
        self.sw = np.where(s.link_is_bend, np.sqrt(k), np.sqrt(STRETCH_PENALTY * max(1.0, k)))
        self.links, self.rest, self.is_bend = s.links, s.link_rest_length, s.link_is_bend
        rows, cols = [], []
        for end in (0, 1):
            d = dof[self.links[:, end]]
            ok = d >= 0
            for a in range(3):
                rows.append(np.flatnonzero(ok))
                cols.append(3 * d[ok] + a)
        r, c = np.concatenate(rows), np.concatenate(cols)
        self.sparsity = sp.coo_matrix((np.ones(len(r)), (r, c)),
                                      shape=(len(self.links), 3 * int(free.sum()))).tocsr()

    def _residual(self, q: np.ndarray) -> np.ndarray:
        x = self.x.copy()
        x[self.free] = q.reshape(-1, 3)
        d = x[self.links[:, 0]] - x[self.links[:, 1]]
        c = np.sqrt((d * d).sum(1)) - self.rest
        c = np.where(self.is_bend, np.minimum(c, 0.0), c)
        return self.sw * c

    def _solve(self, budget: int) -> None:
        from scipy.optimize import least_squares

        res = least_squares(self._residual, self.x[self.free].ravel(), jac_sparsity=self.sparsity,
                            method="trf", tr_solver="lsmr", max_nfev=int(budget),
                            x_scale="jac")
        self.x[self.free] = res.x.reshape(-1, 3)

    def frame(self) -> None:
        self.x[self.p.grabbed] = self._targets
        self._solve(self.budget)

    def relax(self, budget: int, tolerance: float = 0.0) -> None:
        self._solve(budget)

    def positions(self) -> np.ndarray:
        return self.x


class PypbdMethod(Method):
    """pypbd's TimeStepController (one sub-step, ``budget`` position iterations, no
    velocity iterations) on a TriangleModel of the same mesh.  Stretch: a
    DistanceConstraint per edge, stiffness 1.  Bending: a DistanceConstraint per bend
    link with stiffness k (pypbd's is bilateral and its stiffness is a per-iteration
    fraction, ours is unilateral with XPBD compliance 1/k).  Grabbed vertices get mass
    0; gravity cannot be changed from Python, so the time step is 1e-5 s (gravity moves
    a vertex 1e-9 per step).  pypbd keeps velocities, so each frame starts from its own
    inertial prediction (a warm start like ours).  Rest lengths are taken from the flat
    pattern (the model is built flat, then its particles are moved to the start)."""

    name = "pypbd"
    DT = 1e-5

    @staticmethod
    def available() -> bool:
        try:
            import pypbd  # noqa: F401
        except ImportError:
            return False
        return True

    def prepare(self, problem: Problem, budget: int = 1, tolerance: float = 0.0) -> None:
        import pypbd

        s = problem.sheet
        self.p, self.budget = problem, budget
        sim = pypbd.Simulation.getCurrent()
        sim.initDefault()
        model = sim.getModel()
        model.cleanup()
        # pypbd takes rest lengths from the positions when a constraint is added: build
        # the model flat (the pattern's rest state), then move it to the start
        model.addTriangleModel(list(s.flat_positions()), s.triangles.ravel().tolist())
        self.particles = model.getParticles()
        for i, j in s.edges:
            model.addDistanceConstraint(int(i), int(j), 1.0)
        for i, j in s.bend_edges:
            model.addDistanceConstraint(int(i), int(j), float(problem.bend_stiffness))
        for v, p in enumerate(problem.start):
            self.particles.setPosition(v, p)
        # the constraint groups (pypbd's parallel colouring) of an earlier model linger
        # after cleanup(): rebuild them, or the new constraints are not all projected
        model.initConstraintGroups()
        for v in problem.grabbed:
            self.particles.setMass(int(v), 0.0)
        ts = sim.getTimeStep()
        tsc = pypbd.TimeStepController
        _set(ts, tsc.NUM_SUB_STEPS, 1)
        _set(ts, tsc.MAX_ITERATIONS_V, 0)
        pypbd.TimeManager.getCurrent().setTimeStepSize(self.DT)
        self.ts, self.model, self.tsc = ts, model, tsc
        self._budget = None
        if self.particles.getNumberOfParticles() != s.n_vertices:
            raise RuntimeError("pypbd model was not reset between problems")

    def _step(self, budget: int) -> None:
        if budget != self._budget:
            _set(self.ts, self.tsc.MAX_ITERATIONS, int(budget))
            self._budget = budget
        self.ts.step(self.model)

    def frame(self) -> None:
        for v, t in zip(self.p.grabbed, self._targets, strict=True):
            self.particles.setPosition(int(v), t)
        self._step(self.budget)

    def relax(self, budget: int, tolerance: float = 0.0) -> None:
        self._step(budget)

    def positions(self) -> np.ndarray:
        return np.array(self.particles.getVertices(), dtype=np.float64).reshape(-1, 3)


def _set(obj, pid: int, value: int) -> None:
    """pypbd's time-step parameters are unsigned ints (setValueInt says 'Type mismatch')."""
    obj.setValueUInt(pid, int(value))


#: the peers the benchmark runs beside paperpbd's own methods
PEERS = ("jacobi", "scipy-lsq", "pypbd")


def method_names() -> list[str]:
    """Every method the benchmark knows: paperpbd's solvers, then the peers."""
    from paperpbd.solvers import METHOD_NAMES

    return [*METHOD_NAMES, *PEERS]


def all_methods(names: list[str] | None = None) -> tuple[list[Method], list[str]]:
    """The methods to run and the lines saying which were skipped and why."""
    from paperpbd.solvers import METHOD_NAMES

    wanted = names or method_names()
    methods, skipped = [], []
    for name in wanted:
        if name in METHOD_NAMES:
            methods.append(PaperpbdMethod(name))
        elif name == "jacobi":
            methods.append(JacobiMethod())
        elif name == "scipy-lsq":
            methods.append(ScipyLeastSquaresMethod())
        elif name == "pypbd":
            if PypbdMethod.available():
                methods.append(PypbdMethod())
            else:
                skipped.append(f"pypbd: not installed ({PYPBD_INSTALL}); skipped")
        else:
            skipped.append(f"{name}: unknown method; skipped")
    return methods, skipped

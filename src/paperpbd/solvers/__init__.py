"""Solvers of the paper's energy; all share the Solver interface (solvers/base.py)."""

from paperpbd.errors import SceneError
from paperpbd.model import Model
from paperpbd.solvers.base import Solver
from paperpbd.solvers.gs import GaussSeidelSolver
from paperpbd.solvers.hybrid import HybridSolver
from paperpbd.solvers.newton import GaussNewtonSolver
from paperpbd.solvers.pd import ProjectiveDynamics

#: method name (as in scenes and the CLI) -> solver class
METHODS: dict[str, type[Solver]] = {
    GaussSeidelSolver.name: GaussSeidelSolver,
    GaussNewtonSolver.name: GaussNewtonSolver,
    HybridSolver.name: HybridSolver,
    ProjectiveDynamics.name: ProjectiveDynamics,
}


#: every name a scene or the CLI accepts: the methods, and ``auto``
METHOD_NAMES = ("auto", *sorted(METHODS))


def resolve_method(method: str, sheet) -> str:
    # sheet: a SheetModel or a Model (anything with n_vertices)
    """``auto``: newton on sheets where its Gauss-Newton steps are cheap (at most
    HybridSolver.GN_MAX_VERTICES vertices: the figure scenes settle lowest with it),
    hybrid above (a 10k-vertex drag keeps every frame under strain 1e-3 at ~3 ms a
    frame where newton takes 0.7 s an iteration).  Other names are returned as given."""
    if method != "auto":
        return method
    return "newton" if sheet.n_vertices <= HybridSolver.GN_MAX_VERTICES else "hybrid"


def make_solver(method: str, model: Model) -> Solver:
    try:
        cls = METHODS[resolve_method(method, model)]
    except KeyError:
        raise SceneError(f"unknown solver method '{method}'; valid methods: "
                         f"{', '.join(METHOD_NAMES)}") from None
    return cls(model)


__all__ = ["METHODS", "METHOD_NAMES", "GaussNewtonSolver", "GaussSeidelSolver", "HybridSolver",
           "ProjectiveDynamics", "Solver", "make_solver", "resolve_method"]

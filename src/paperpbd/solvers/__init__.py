"""Solvers of the paper's energy; all share the Solver interface (solvers/base.py)."""

from paperpbd.solvers.base import Solver
from paperpbd.solvers.gs import GaussSeidelSolver
from paperpbd.solvers.hybrid import HybridSolver
from paperpbd.solvers.newton import GaussNewtonSolver

#: method name (as in scenes and the CLI) -> solver class
METHODS: dict[str, type[Solver]] = {
    GaussSeidelSolver.name: GaussSeidelSolver,
    GaussNewtonSolver.name: GaussNewtonSolver,
    HybridSolver.name: HybridSolver,
}


def make_solver(method: str, sheet, bend_stiffness: float = 0.05) -> Solver:
    from paperpbd.errors import SceneError

    try:
        cls = METHODS[method]
    except KeyError:
        raise SceneError(f"unknown solver method '{method}'; valid methods: "
                         f"{', '.join(sorted(METHODS))}") from None
    return cls(sheet, bend_stiffness)


__all__ = ["METHODS", "GaussNewtonSolver", "GaussSeidelSolver", "Solver", "make_solver"]

"""paperpbd: a papercraft assembly simulator.

Data flows one way: pattern -> SheetModel -> Simulator (State + solver) -> metrics / outputs.
"""

import os

# numba's OpenMP threads spin-wait between parallel kernels by default; on a loaded
# machine that makes colour-by-colour sweeps ~20x slower.  Set before any kernel runs.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from paperpbd import metrics, pattern  # noqa: E402
from paperpbd.errors import PaperpbdError, PatternError, SceneError, SolverError  # noqa: E402
from paperpbd.pattern import Pattern, load_pattern, write_mesh  # noqa: E402
from paperpbd.scene import load_scene, run_scene  # noqa: E402
from paperpbd.sheet import SheetModel  # noqa: E402
from paperpbd.simulator import Simulator  # noqa: E402
from paperpbd.state import State  # noqa: E402

patterns = pattern  # the generators: pp.patterns.rectangle(...)

__all__ = [
    "PaperpbdError",
    "Pattern",
    "PatternError",
    "SceneError",
    "SheetModel",
    "Simulator",
    "SolverError",
    "State",
    "load_pattern",
    "load_scene",
    "metrics",
    "patterns",
    "run_scene",
    "write_mesh",
]

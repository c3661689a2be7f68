"""paperpbd: a papercraft assembly simulator.

Data flows one way: pattern -> SheetModel -> Simulator (State + solver) -> metrics / outputs.
"""

from paperpbd import metrics, pattern
from paperpbd.errors import PaperpbdError, PatternError, SceneError, SolverError
from paperpbd.pattern import Pattern, load_pattern, write_mesh
from paperpbd.scene import load_scene, run_scene
from paperpbd.sheet import SheetModel
from paperpbd.simulator import Simulator
from paperpbd.state import State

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

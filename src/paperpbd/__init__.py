"""paperpbd: a papercraft assembly simulator.

Data flows one way: pattern -> SheetModel -> Simulator (State + solver) -> shaping ->
scene -> render / outputs (the layers: docs/architecture.md).

``import paperpbd`` loads only this file: every name below is imported on first use
(PEP 562), so that a script that only reads patterns never compiles the kernels or
starts the renderer, and importing sets nothing in the process environment.
"""

from __future__ import annotations

import importlib

#: public name -> (module, attribute or None for the module itself)
_LAZY = {
    "PaperpbdError": ("paperpbd.errors", "PaperpbdError"),
    "PatternError": ("paperpbd.errors", "PatternError"),
    "SceneError": ("paperpbd.errors", "SceneError"),
    "SolverError": ("paperpbd.errors", "SolverError"),
    "Pattern": ("paperpbd.pattern", "Pattern"),
    "load_pattern": ("paperpbd.pattern", "load_pattern"),
    "write_mesh": ("paperpbd.pattern", "write_mesh"),
    "load_scene": ("paperpbd.scene", "load_scene"),
    "run_scene": ("paperpbd.scene", "run_scene"),
    "SheetModel": ("paperpbd.sheet", "SheetModel"),
    "Simulator": ("paperpbd.simulator", "Simulator"),
    "State": ("paperpbd.state", "State"),
    "metrics": ("paperpbd.metrics", None),
    "pattern": ("paperpbd.pattern", None),
    "patterns": ("paperpbd.pattern", None),  # the generators: pp.patterns.rectangle(...)
    "shaping": ("paperpbd.shaping", None),
}

__all__ = sorted(set(_LAZY) - {"pattern"})


def __getattr__(name: str):
    try:
        module, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'paperpbd' has no attribute '{name}'") from None
    value = importlib.import_module(module)
    if attr is not None:
        value = getattr(value, attr)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

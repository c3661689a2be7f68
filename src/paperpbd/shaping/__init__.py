"""Developable shaping (paper section 4): initial states that are cylinders and cones.

A shaping call takes the sheet, the current positions and the constraint points A, B
and returns a ``Shaping`` (new positions, targets for A and B, info); the solver then
cleans up.  See docs/shaping.md.
"""

from paperpbd.shaping.auto import choose_shape
from paperpbd.shaping.common import Shaping, ShapingError, influence_range
from paperpbd.shaping.cone import apex_check, cone, cone_map, find_apex, paper_apex
from paperpbd.shaping.cylinder import cylinder, exact_turn, nonrotating, roll_map
from paperpbd.shaping.multicone import add_cone, several_cones

__all__ = ["Shaping", "ShapingError", "add_cone", "apex_check", "choose_shape", "cone",
           "cone_map", "cylinder", "exact_turn", "find_apex", "influence_range",
           "nonrotating", "paper_apex", "roll_map", "several_cones", "shape"]


def shape(kind: str, sheet, positions, a: int, b: int, **kw) -> Shaping:
    """Dispatch to ``cylinder`` or ``cone`` (``auto``: ``choose_shape``)."""
    if sheet.piece[a] != sheet.piece[b]:
        raise ShapingError(f"constraint points {a} and {b} are on different pieces "
                           f"({sheet.piece[a]} and {sheet.piece[b]}); a {kind} shapes one piece")
    if kind == "auto":
        kind = choose_shape(sheet, a, b)
    if kind == "cylinder":
        kw.pop("apex", None)
        return cylinder(sheet, positions, a, b, **kw)
    if kind == "cone":
        return cone(sheet, positions, a, b, **kw)
    raise ShapingError(f"unknown shape '{kind}' (valid: cylinder, cone, auto)")

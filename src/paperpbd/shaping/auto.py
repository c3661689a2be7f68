"""Choosing cylinder or cone automatically (the paper's future work, section 6), and
``shape``, which dispatches to either.

Rule: a cone when the sheet has a valid cone apex for A and B (see ``cone.find_apex``:
a boundary vertex from which the boundary runs straight to A on one side and to B on
the other, with equal lengths, both visible) whose angle between A and B is not a
straight angle -- a sector corner or the tip of a dart; otherwise a cylinder.  A
vertex in the middle of a straight edge passes the apex test with a 180 degree angle
(joining two corners of one edge), and paper joined that way rolls, so it gives a
cylinder.
"""

from __future__ import annotations

import numpy as np

from paperpbd.shaping.common import Shaping, ShapingError, keep_other_pieces
from paperpbd.shaping.cone import apex_angle, cone, find_apex
from paperpbd.shaping.cylinder import cylinder
from paperpbd.sheet import SheetModel

#: angles within this of 180 degrees count as a straight edge, not a corner
STRAIGHT_TOLERANCE = np.radians(1.0)


def choose_shape(sheet: SheetModel, a: int, b: int) -> str:
    """'cone' or 'cylinder' for joining constraint points A and B."""
    try:
        apex, report = find_apex(sheet, a, b)
    except ShapingError:
        return "cylinder"
    if not report.get("valid"):
        return "cylinder"
    phi = apex_angle(sheet, apex, a, b)
    return "cylinder" if abs(phi - np.pi) < STRAIGHT_TOLERANCE else "cone"


def shape(kind: str, sheet: SheetModel, positions, a: int, b: int, **kw) -> Shaping:
    """Dispatch to ``cylinder`` or ``cone`` (``auto``: ``choose_shape``)."""
    if sheet.piece[a] != sheet.piece[b]:
        raise ShapingError(f"constraint points {a} and {b} are on different pieces "
                           f"({sheet.piece[a]} and {sheet.piece[b]}); a {kind} shapes one piece")
    if kind == "auto":
        kind = choose_shape(sheet, a, b)
    if kind == "cylinder":
        kw.pop("apex", None)
        kw.pop("region", None)
        res = cylinder(sheet, positions, a, b, **kw)
    elif kind == "cone":
        res = cone(sheet, positions, a, b, **kw)
    else:
        raise ShapingError(f"unknown shape '{kind}' (valid: cylinder, cone, auto)")
    res.positions = keep_other_pieces(sheet, positions, res.positions, sheet.piece[a])
    return res

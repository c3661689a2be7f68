"""Developable shaping (paper section 4): initial states that are cylinders and cones.

A shaping call takes the sheet, the current positions and the constraint points A, B
and returns a ``Shaping`` (new positions, targets for A and B, info); the solver then
cleans up.  ``shape_simulator`` applies one to a Simulator through its API.  See
docs/shaping.md.
"""

from paperpbd.shaping.auto import choose_shape, shape
from paperpbd.shaping.common import SIDES, VARIANTS, Shaping, ShapingError, influence_range
from paperpbd.shaping.cone import (
    apex_angle,
    apex_check,
    cone,
    cone_map,
    find_apex,
    paper_apex,
    several_cones,
)
from paperpbd.shaping.cylinder import cylinder, exact_turn, nonrotating, roll_map
from paperpbd.shaping.multicone import add_cone
from paperpbd.shaping.simulate import carry_targets, shape_frames, shape_simulator

__all__ = ["SIDES", "VARIANTS", "Shaping", "ShapingError", "add_cone", "apex_angle",
           "apex_check", "carry_targets", "choose_shape", "cone", "cone_map", "cylinder",
           "exact_turn", "find_apex", "influence_range", "nonrotating", "paper_apex",
           "roll_map", "several_cones", "shape", "shape_frames", "shape_simulator"]

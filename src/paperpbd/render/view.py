"""The scene's ``"view"`` section, as the renderer reads it: ``paperpbd.scene_view``
(it lives in the scene layer, below render/, so that scenes validate it without
importing the renderer)."""

from paperpbd.scene_view import DEFAULT_DIRECTION, DEFAULT_STRAIN_RANGE, View, parse_view

__all__ = ["DEFAULT_DIRECTION", "DEFAULT_STRAIN_RANGE", "View", "parse_view"]

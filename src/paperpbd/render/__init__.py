"""Pictures and windows: off-screen renders, GIFs, scene playback, the live window.

pyvista is imported only when something is drawn (render/offscreen.py, window.py);
the scene's ``"view"`` section is ``paperpbd.scene_view``, re-exported here.
"""

from paperpbd.render.view import View, parse_view

__all__ = ["View", "parse_view"]

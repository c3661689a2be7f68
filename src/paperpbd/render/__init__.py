"""Pictures and windows: off-screen renders, GIFs, scene playback, the live window.

Importing this package registers the scene's ``"view"`` section; pyvista itself is
imported only when something is drawn.
"""

from paperpbd.render.view import View, parse_view

__all__ = ["View", "parse_view"]

"""The scene's optional ``"view"`` section: camera, window size, strain colour map.

Kept free of pyvista (and of the rest of paperpbd) so that loading a scene never
imports the renderer: ``scene.EXTRA_SECTIONS`` names ``parse_view``, validated values
land in ``scene.extras["view"]`` as a :class:`View`, and ``render/`` draws with them.

JSON form (every key optional)::

    "view": {"camera": {"position": [x, y, z], "focal_point": [x, y, z], "up": [x, y, z]},
             "direction": [dx, dy, dz],
             "window_size": [800, 600],
             "strain": false,
             "strain_range": [1e-6, 1e-2],
             "multi_samples": 4,
             "shading": "smooth"}

Without ``camera`` the camera is placed automatically, looking at the sheet from
``direction`` (from the focal point towards the eye), and stays fixed for the scene.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: default eye direction (from the focal point): in front, below the pattern's y axis, above it
DEFAULT_DIRECTION = (0.35, -1.0, 0.9)
#: default strain colour range (log scale): the interactive target 1e-3 sits in the upper half
DEFAULT_STRAIN_RANGE = (1e-6, 1e-2)


@dataclass(frozen=True)
class View:
    """How a scene is looked at.

    Attributes:
        camera: ((3,), (3,), (3,)) position, focal point, view-up, or None for automatic.
        direction: (3,) eye direction used by the automatic camera.
        window_size: (width, height) in pixels.
        strain: colour the sheet by edge strain instead of its texture.
        strain_range: (lo, hi) strain values at the two ends of the (log) colour bar.
        multi_samples: MSAA samples (0 = no anti-aliasing; on a software renderer such as
            llvmpipe 4 samples cost about twice the frame time).
        shading: "smooth" (lighting from vertex normals) or "flat" (one normal a triangle).
    """

    camera: tuple | None = None
    direction: tuple = DEFAULT_DIRECTION
    window_size: tuple[int, int] = (800, 600)
    strain: bool = False
    strain_range: tuple[float, float] = DEFAULT_STRAIN_RANGE
    multi_samples: int = 4
    shading: str = "smooth"


def parse_view(value: Any, c, path: str) -> View:
    """Validate a ``"view"`` section and return a View; ``c`` is the scene's Checker
    (``scene.Checker``: its messages name the file and key path)."""
    c.keys(value, path, optional=("camera", "direction", "window_size", "strain",
                                  "strain_range", "multi_samples", "shading"))
    camera = None
    if "camera" in value:
        cam = c.keys(value["camera"], f"{path}.camera", required=("position", "focal_point"),
                     optional=("up",))
        pos = c.vector(cam["position"], f"{path}.camera.position")
        foc = c.vector(cam["focal_point"], f"{path}.camera.focal_point")
        up = c.vector(cam.get("up", [0, 0, 1]), f"{path}.camera.up")
        if np.linalg.norm(pos - foc) == 0:
            c.fail(f"{path}.camera", "position and focal_point coincide")
        if np.linalg.norm(np.cross(up, pos - foc)) <= 1e-9 * np.linalg.norm(pos - foc) * \
                max(np.linalg.norm(up), 1e-300):
            c.fail(f"{path}.camera.up", "is parallel to the viewing direction (or zero)")
        camera = (tuple(pos), tuple(foc), tuple(up))
    direction = DEFAULT_DIRECTION
    if "direction" in value:
        d = c.vector(value["direction"], f"{path}.direction")
        if np.linalg.norm(d) == 0:
            c.fail(f"{path}.direction", "must not be the zero vector")
        direction = tuple(d)
    size = (800, 600)
    if "window_size" in value:
        ws = c.list(value["window_size"], f"{path}.window_size")
        if len(ws) != 2:
            c.fail(f"{path}.window_size", f"expected [width, height], got {ws}")
        size = (c.integer(ws[0], f"{path}.window_size[0]", 16, 8192),
                c.integer(ws[1], f"{path}.window_size[1]", 16, 8192))
    strain = value.get("strain", False)
    if not isinstance(strain, bool):
        c.fail(f"{path}.strain", f"expected true or false, got {strain!r}")
    rng = DEFAULT_STRAIN_RANGE
    if "strain_range" in value:
        r = c.list(value["strain_range"], f"{path}.strain_range")
        if len(r) != 2:
            c.fail(f"{path}.strain_range", f"expected [lo, hi], got {r}")
        lo = c.number(r[0], f"{path}.strain_range[0]", 0, lo_open=True)
        hi = c.number(r[1], f"{path}.strain_range[1]", 0, lo_open=True)
        if not lo < hi:
            c.fail(f"{path}.strain_range", f"lo must be below hi, got [{lo:g}, {hi:g}]")
        rng = (lo, hi)
    ms = 4
    if "multi_samples" in value:
        ms = c.integer(value["multi_samples"], f"{path}.multi_samples", 0)
        if ms > 16:
            c.fail(f"{path}.multi_samples", f"must be <= 16, got {ms}")
    shading = c.string(value.get("shading", "smooth"), f"{path}.shading", ["smooth", "flat"])
    return View(camera, direction, size, strain, rng, ms, shading)


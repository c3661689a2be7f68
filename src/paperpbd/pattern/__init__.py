"""What comes in: patterns from mesh files (pattern/io.py), generators (generate.py) and
images (image.py)."""

from paperpbd.pattern.generate import GENERATORS, annulus_sector, rectangle, sector, slit_rectangle
from paperpbd.pattern.io import load_pattern, write_mesh
from paperpbd.pattern.pattern import Pattern

__all__ = [
    "GENERATORS",
    "Pattern",
    "annulus_sector",
    "load_pattern",
    "rectangle",
    "sector",
    "slit_rectangle",
    "write_mesh",
]

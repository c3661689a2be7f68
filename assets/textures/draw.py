"""Draws the bundled texture images (nothing here is fetched): python assets/textures/draw.py

- strip_design.png (1024 x 256, RGB): the printed design of the 1 x 0.25 strip: a hue
  band along its length, a grid every 0.05, and labels, so bending and rolling show.
- house.png (512 x 512, RGBA): a house front on a transparent background, with a door
  cut into its bottom edge (a concave notch) and a round window (a hole): the input
  of the mesh-from-image example (`paperpbd mesh assets/textures/house.png ...`).
"""

from __future__ import annotations

import colorsys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

HERE = Path(__file__).resolve().parent


def strip_design(width: int = 1024, height: int = 256) -> Image.Image:
    x = np.linspace(0.0, 1.0, width)
    rgb = np.array([colorsys.hsv_to_rgb(0.92 * t, 0.55, 0.97) for t in x])
    img = np.repeat((rgb * 255).astype(np.uint8)[None, :, :], height, axis=0)
    # a lighter middle band so top and bottom edges read differently
    img[height // 3: 2 * height // 3] = (0.55 * img[height // 3: 2 * height // 3] + 0.45 * 255)
    im = Image.fromarray(img)
    d = ImageDraw.Draw(im)
    step = width // 20  # 0.05 of the strip's length
    for k in range(21):
        d.line([(k * step, 0), (k * step, height)], fill=(40, 40, 60), width=2)
    for k in range(6):
        y = k * height // 5
        d.line([(0, y), (width, y)], fill=(40, 40, 60), width=2)
    for k in range(0, 20, 2):
        d.text((k * step + 8, height // 2 - 6), f"{k / 20:.1f}", fill=(20, 20, 20))
    d.text((8, 8), "paperpbd strip: printed side", fill=(10, 10, 10))
    return im


def house(size: int = 512) -> Image.Image:
    """House front: walls [96, 416] x [200, 456], roof apex (256, 56); door [216, 296] x
    [336, 456] (open at the bottom edge); round window centre (256, 260), radius 36."""
    im = Image.new("RGBA", (size, size), (0, 0, 0, 0))
    d = ImageDraw.Draw(im)
    d.rectangle([96, 200, 416, 456], fill=(196, 92, 64, 255))  # brick walls
    for row, y in enumerate(range(200, 456, 16)):  # mortar lines
        d.line([(96, y), (416, y)], fill=(150, 70, 50, 255), width=2)
        off = 0 if row % 2 == 0 else 16
        for x in range(96 + off, 416, 32):
            d.line([(x, y), (x, y + 16)], fill=(150, 70, 50, 255), width=2)
    d.polygon([(72, 200), (256, 56), (440, 200)], fill=(60, 90, 160, 255))  # roof
    d.rectangle([216, 336, 296, 456], fill=(0, 0, 0, 0))  # door: notch in the bottom edge
    d.ellipse([220, 224, 292, 296], fill=(0, 0, 0, 0))  # window: a hole
    return im


def main() -> None:
    strip_design().save(HERE / "strip_design.png", optimize=True)
    house().save(HERE / "house.png", optimize=True)


if __name__ == "__main__":
    main()

"""Pictures of the gallery's scenes (assets/gallery/*.json), each played to its end by
the scene runner: docs/images/gallery_NAME.png, their montage docs/images/gallery.png
(README's Gallery section) and the cube net folding up and zipping,
docs/images/gallery_cube_fold.gif.

    PYTHONPATH=src python docs/make_gallery_pictures.py
"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GALLERY = ROOT / "assets" / "gallery"
OUT = ROOT / "docs" / "images"
TILE = (320, 240)
#: scene, picture name, caption
SCENES = [("cube_net_fold", "cube_net", "cube net"),
          ("cube_net_tabs_fold", "cube_net_tabs", "cube net with tabs"),
          ("pyramid_fold", "pyramid", "two-piece pyramid"),
          ("lampshade_close", "lampshade", "lampshade band"),
          ("cone_close", "cone", "cone"),
          ("waterbomb_fold", "waterbomb", "waterbomb, half folded"),
          ("popup_card_fold", "popup_card", "pop-up card")]


def paperpbd(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "paperpbd", *args, "-q"], check=True, cwd=ROOT)


def main() -> None:
    from PIL import Image, ImageDraw

    tiles = []
    for scene, name, caption in SCENES:
        png = OUT / f"gallery_{name}.png"
        paperpbd("render", str(GALLERY / f"{scene}.json"), "-o", str(png), "--size", "480x360")
        tile = Image.open(png).convert("RGB").resize(TILE, Image.LANCZOS)
        ImageDraw.Draw(tile).text((8, 8), caption, fill=(0, 0, 0))
        tiles.append(tile)
        print(f"wrote {png.relative_to(ROOT)}")
    columns = 4
    rows = -(-len(tiles) // columns)
    sheet = Image.new("RGB", (columns * TILE[0], rows * TILE[1]), (255, 255, 255))
    for k, tile in enumerate(tiles):
        sheet.paste(tile, ((k % columns) * TILE[0], (k // columns) * TILE[1]))
    ImageDraw.Draw(sheet).text(((columns - 1) * TILE[0] + 20, (rows - 1) * TILE[1] + 100),
                               "assets/gallery/*.json\nplayed by paperpbd run",
                               fill=(0, 0, 0))
    sheet.save(OUT / "gallery.png")
    print(f"wrote {(OUT / 'gallery.png').relative_to(ROOT)}")
    gif = OUT / "gallery_cube_fold.gif"
    paperpbd("interactive", str(GALLERY / "cube_net_fold.json"), "--offscreen", "--gif",
             str(gif), "--every", "5", "--gif-width", "360", "--size", "480x360")
    print(f"wrote {gif.relative_to(ROOT)}")


if __name__ == "__main__":
    main()

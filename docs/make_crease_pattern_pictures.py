"""Pictures of Origami Simulator's crease patterns (../shared/data/svg, the test data
beside this checkout) folded by the scene runner: docs/images/os_NAME.png and their
montage docs/images/os_patterns.png (docs/assembly.md), and one line of figures each.

    PYTHONPATH=src python docs/make_crease_pattern_pictures.py [--data DIR]

Every line of a pattern goes to the same fraction of its drawn angle over 20 frames, a
point near the centre held, then a solve; the scenes are written to a temporary folder.
"""

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "images"
TILE = (320, 240)
#: file, pattern options, fraction, held point (drawing units), caption
PATTERNS = [
    ("miura-ori", {"flat_faces": True}, 0.5, [645, 900], "miura-ori, faces flat, 0.5"),
    ("hypar", {"colours": {"undriven": None}}, 0.5, [576, 598],
     "hypar, undriven lines out, 0.5"),
    ("brochurefold", {"flat_faces": True}, 0.5, [1870, 4176], "brochurefold, faces flat, 0.5"),
    ("honeycombKiri", {"flat_faces": True}, 0.5, [1710, 3456], "honeycombKiri, faces flat, 0.5"),
    ("cubeunwrapping", {"flat_faces": True}, 1.0, [1388, 1104], "cubeunwrapping, faces flat, 1"),
]


def paperpbd(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "paperpbd", *args, "-q"], check=True, cwd=ROOT)


def main() -> None:
    from PIL import Image, ImageDraw

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data" / "svg")
    a = ap.parse_args()
    if not a.data.is_dir():
        sys.exit(f"{a.data}: no such folder (Origami Simulator's SVGs; --data DIR)")
    tiles = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, options, fraction, near, caption in PATTERNS:
            scene = Path(tmp) / f"{name}.json"
            scene.write_text(json.dumps({
                "description": caption,
                "pattern": {"file": str(a.data / f"{name}.svg"), **options},
                "steps": [{"grab": [{"near": near}]},
                          {"fold": {"creases": "all", "fraction": fraction, "frames": 20}},
                          {"solve": {"tolerance": 1e-6, "max_iterations": 300}}]}))
            metrics = Path(tmp) / f"{name}.metrics.json"
            paperpbd("run", str(scene), "--metrics", str(metrics))
            m = json.loads(metrics.read_text())
            print(f"{name}: {m['vertices']} vertices, worst frame strain "
                  f"{m['max_frame_strain']:.2g}, after the solve {m['max_strain']:.2g}, "
                  f"largest crease error {m['max_crease_error_deg']:.3g} deg, "
                  f"{m['wall_time']:.1f} s")
            png = OUT / f"os_{name}.png"
            paperpbd("render", str(scene), "-o", str(png), "--size", "480x360")
            tile = Image.open(png).convert("RGB").resize(TILE, Image.LANCZOS)
            ImageDraw.Draw(tile).text((8, 8), caption, fill=(0, 0, 0))
            tiles.append(tile)
            print(f"wrote {png.relative_to(ROOT)}")
    sheet = Image.new("RGB", (len(tiles) * TILE[0], TILE[1]), (255, 255, 255))
    for k, tile in enumerate(tiles):
        sheet.paste(tile, (k * TILE[0], 0))
    sheet.save(OUT / "os_patterns.png")
    print(f"wrote {(OUT / 'os_patterns.png').relative_to(ROOT)}")


if __name__ == "__main__":
    main()

"""Regenerate every measured table and picture in docs/ (so that none goes stale).

    python bench/docs.py                  # everything (a few minutes on 2 shared cores)
    python bench/docs.py --only pictures  # one part: shaping, strain, pictures, speed, bench,
                                          # meshes, pieces, sessions, large,
                                          # large-shape, large-drag

Each generated part of a markdown file sits between ``<!-- docs.py:begin NAME -->`` and
``<!-- docs.py:end NAME -->`` and is rewritten whole, ending with a line that names
the command, the git commit and the machine it came from (``provenance``);
tests/test_docs.py checks that every measured table in docs/ carries such a line.
Pictures go to docs/images.  ``--only bench`` runs the quick benchmark
(``python -m paperpbd bench --quick``) into docs/benchmarks/quick and docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import re
import subprocess
import sys
import tempfile
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
IMAGES = DOCS / "images"
COMMAND = "python bench/docs.py"
#: what every generated block ends with; tests/test_docs.py reads the same pattern
PROVENANCE = re.compile(r"Made by `(?P<command>python [^`]+)` at commit "
                        r"(?P<commit>[0-9a-f]{7,40})")

sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "src"))


# ---------------------------------------------------------------------------- provenance


def git_commit() -> str:
    """The short commit of the checkout, with '+changes' when src/, bench/ or assets/
    differ from it (a table made from uncommitted code says so)."""
    def git(*args):
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                              check=False).stdout.strip()

    commit = git("rev-parse", "--short=10", "HEAD") or "0000000"
    dirty = git("status", "--porcelain", "--", "src", "bench", "assets")
    return commit + (" (+ uncommitted changes)" if dirty else "")


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    import numba
    import scipy

    return (f"{os.cpu_count()} x {cpu}, {platform.system()} {platform.machine()}, Python "
            f"{platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__},"
            f" numba {numba.__version__}")


def provenance(command: str = COMMAND) -> str:
    when = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    return (f"Made by `{command}` at commit {git_commit()} on {when}, on {machine()}.")


def replace_block(path: Path, name: str, text: str) -> None:
    """Rewrite the block ``name`` of a markdown file (its markers must be there)."""
    doc = path.read_text()
    begin, end = f"<!-- docs.py:begin {name} -->", f"<!-- docs.py:end {name} -->"
    if begin not in doc or end not in doc:
        raise SystemExit(f"{path}: no {begin} ... {end} block")
    head, rest = doc.split(begin, 1)
    _, tail = rest.split(end, 1)
    path.write_text(f"{head}{begin}\n{text.strip()}\n{end}{tail}")
    print(f"updated {path.relative_to(ROOT)} [{name}]", flush=True)


def _cli(*argv: str) -> None:
    from paperpbd.cli.main import main

    rc = main(list(argv))
    if rc != 0:
        raise SystemExit(f"paperpbd {' '.join(argv)}: exit status {rc}")


# ---------------------------------------------------------------------------- parts


def shaping() -> None:
    """docs/shaping.md: the figure scenes per variant, and the 10k shaping call timings."""
    from bench import shaping_table

    rows = shaping_table.scene_rows()
    text = "\n".join([shaping_table.SCENE_HEADER] + [shaping_table._row_text(r) for r in rows])
    replace_block(DOCS / "shaping.md", "shaping-scenes", f"{text}\n\n{provenance()}")
    timings = shaping_table.timing_rows()
    lines = ["| shaping call | vertices | ms (best of 5) |", "|---|---|---|"]
    lines += [f"| {r['call']} | {r['vertices']} | {r['seconds'] * 1e3:.1f} |" for r in timings]
    replace_block(DOCS / "shaping.md", "shaping-timings", "\n".join(lines) + "\n\n"
                  + provenance())


def strain() -> None:
    """docs/images/strain_map.png and the sentence under it in docs/rendering.md."""
    from paperpbd import metrics
    from paperpbd.scene import load_scene, run_scene

    scene_path = ROOT / "assets" / "scenes" / "strip_free_drag.json"
    out = IMAGES / "strain_map.png"
    _cli("render", str(scene_path), "-o", str(out), "-q")
    scene = load_scene(scene_path)
    run = run_scene(scene)
    strain = metrics.edge_strain(scene.sheet, run.sim.positions)
    worst = int(np.argmax(strain))
    i, j = scene.sheet.edges[worst]
    x = 0.5 * (scene.pattern.rest[i, 0] + scene.pattern.rest[j, 0])
    lo, hi = scene.pattern.rest[:, 0].min(), scene.pattern.rest[:, 0].max()
    where = ("next to the pulled end" if x > lo + 0.75 * (hi - lo) else
             "next to the held end" if x < lo + 0.25 * (hi - lo) else "in the middle")
    share = float(np.mean(strain > 1e-3))
    replace_block(DOCS / "rendering.md", "strain-map", f"""
![Strain map of a drag without shaping](images/strain_map.png)

`python -m paperpbd render assets/scenes/strip_free_drag.json -o docs/images/strain_map.png`.
This is the same drag as `strip_roll.json`, but without cylinder shaping (the flat
strip starts only from the Euler arch of its first frame's push) and with
{scene.iterations} Gauss-Newton iterations per frame, too few to keep up with the drag:
the sheet is left stretched.
The largest edge strain is {strain.max():.1e}, {where} (pattern x = {x:.2f});
{100 * share:.0f} % of the edges are stretched by more than 1e-3.

{provenance()}""")


def pictures() -> None:
    """The pictures of docs/rendering.md and README (the GIF, stills, mesh previews), and
    the 'after' pictures of the playback camera, GIF handles and strain bar."""
    from PIL import Image

    scenes = ROOT / "assets" / "scenes"
    _cli("interactive", str(scenes / "strip_roll.json"), "--offscreen", "--gif",
         str(IMAGES / "strip_roll.gif"), "--gif-width", "480", "-q")
    _cli("render", str(scenes / "strip_roll.json"), "-o", str(IMAGES / "strip_roll.png"), "-q")
    _cli("render", str(scenes / "house_curve.json"), "-o", str(IMAGES / "house_curve.png"),
         "--direction", "0.8,-1,0.7", "-q")
    tex = ROOT / "assets" / "textures"
    with tempfile.TemporaryDirectory() as tmp:  # the patterns themselves are not redone
        _cli("mesh", str(tex / "house.png"), "-o", f"{tmp}/house.obj", "--spacing", "16",
             "--preview", str(IMAGES / "house_mesh.png"), "-q")
        _cli("mesh", str(tex / "house.png"), "--points", str(tex / "house_points.csv"), "-o",
             f"{tmp}/house_points.obj", "--preview", str(IMAGES / "house_points_mesh.png"),
             "-q")
        # after: the last playback frame (camera fixed on the whole motion), a GIF frame
        # with handles, the strain bar (the strain map above)
        _cli("interactive", str(scenes / "strip_roll.json"), "--offscreen", "--screenshots",
             f"{tmp}/frames", "--every", "1000", "-q")
        last = sorted(Path(tmp, "frames").glob("frame_*.png"))[-1]
        Image.open(last).save(IMAGES / "after_playback_frame.png")
        gif = Image.open(IMAGES / "strip_roll.gif")
        gif.seek(gif.n_frames // 2)
        gif.convert("RGB").save(IMAGES / "after_gif_frame.png")
        # README: a cone, several darts closed into a dome, a slit sheet (its flap flat)
        parts = []
        for name in ("fig13_cone", "fig14_darts", "fig12b_slit"):
            _cli("render", str(scenes / f"{name}.json"), "-o", f"{tmp}/{name}.png",
                 "--size", "480x360", "-q")
            parts.append(Image.open(f"{tmp}/{name}.png").convert("RGB"))
        strip = Image.new("RGB", (sum(im.width for im in parts), parts[0].height))
        for k, im in enumerate(parts):
            strip.paste(im, (k * parts[0].width, 0))
        strip.save(IMAGES / "shapes.png")
    print("wrote the pictures in docs/images", flush=True)
    replace_block(DOCS / "rendering.md", "pictures", f"""
The pictures on this page, the README's and `docs/images/after_*.png` are made by
`{COMMAND} --only pictures` (`strain_map.png`: `--only strain`).

{provenance(COMMAND + " --only pictures")}""")


SPEED_CASES = [  # (label, method, iterations, multi samples, write screenshots, write a GIF)
    ("gs (30 iterations), `--multi-samples 0`, nothing written", "gs", 30, 0, False, False),
    ("gs, `--multi-samples 4` (the default), nothing written", "gs", 30, 4, False, False),
    ("gs, `--multi-samples 0 --screenshots DIR`", "gs", 30, 0, True, False),
    ("gs, `--multi-samples 4 --screenshots DIR --gif FILE`", "gs", 30, 4, True, True),
    ("hybrid, `--multi-samples 0`", "hybrid", 30, 0, False, False),
    ("newton, 1 iteration, `--multi-samples 0`", "newton", 1, 0, False, False),
]


def speed() -> None:
    """docs/rendering.md: off-screen playback of the 10k-vertex scene, solve and render."""
    import dataclasses

    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    from paperpbd.render.offscreen import play_scene, scene_view
    from paperpbd.scene import load_scene

    lines = ["| options | solve (frames/s) | render (frames/s) | final max strain |",
             "|---------|------------------|-------------------|------------------|"]
    for label, method, iterations, samples, shots, gif in SPEED_CASES:
        scene = load_scene(ROOT / "assets" / "scenes" / "rect10k_drag.json")
        scene.method, scene.iterations = method, iterations
        view = dataclasses.replace(scene_view(scene), multi_samples=samples)
        with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(io.StringIO()):
            stats = play_scene(scene, Path(tmp, "shots") if shots else None, 1,
                               Path(tmp, "a.gif") if gif else None, progress=False, view=view)
        lines.append(f"| {label} | {stats.solve_fps:.1f} | {stats.render_fps:.1f} | "
                     f"{stats.metrics['max_strain']:.1e} |")
        print(lines[-1], flush=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    replace_block(DOCS / "rendering.md", "playback-speed", "\n".join(lines) + "\n\n"
                  + f"Load average {load:.1f} when it ran. "
                  + provenance(COMMAND + " --only speed"))


def bench() -> None:
    """docs/benchmarks.md: the quick benchmark run whole (targets met and missed, every
    case's table, the peers side by side, the machine) and the net assemblies of
    bench/assembly.py, its files in docs/benchmarks/quick."""
    import time

    out = DOCS / "benchmarks" / "quick"
    t = time.perf_counter()
    _cli("bench", "--quick", "--out", str(out))
    wall = time.perf_counter() - t
    from bench import assembly

    nets = io.StringIO()
    with contextlib.redirect_stdout(nets):
        assembly.main()
    report = (out / "results.md").read_text().splitlines()
    body = "\n".join("#" + line if line.startswith("#") else line for line in report[1:])
    pictures = "\n".join(f"![{p.stem}](benchmarks/quick/{p.name})"
                          for p in sorted(out.glob("*.png")))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    replace_block(DOCS / "benchmarks.md", "quick-run", f"""
{body}

### Net assembly: unfolded models folded and glued by their scenes (`python bench/assembly.py`)

Each model unfolded (`unfold`), its scene (fold 60 frames, glue 40 frames, solve to
1e-6) played by the scene runner with the default method; errors in mean edge lengths
after a rigid fit to the model.  Then one straight line of a square folded to 90 degrees
(20 frames, then a solve to 1e-6 of at most 500 iterations), with the fold's rigid motion
(what a fold step does where its creases cut the sheet into a tree of regions), with each
region's last motion continued (what it does where they form loops) and with the solver
alone, in the same run.

```
{nets.getvalue().strip()}
```

### Pictures: max strain against time per case and size

{pictures}

{wall:.0f} s wall, load average {load:.1f} at the end (other work on the machine makes
times up to 2x longer; ratios within the run hold).  The report and its JSON:
[results.md](benchmarks/quick/results.md), [results.json](benchmarks/quick/results.json).
{provenance(COMMAND + " --only bench")}""")


def _table_part(module, block: str, part: str, argv: tuple[str, ...] = ()) -> None:
    """docs/benchmarks.md's ``block``: the table ``bench/<module>.py`` prints with
    ``argv`` (its defaults), its wall time and the provenance of ``--only part``."""
    import importlib
    import time

    run = importlib.import_module(f"bench.{module}")
    t = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        text = run.main(list(argv))
    replace_block(DOCS / "benchmarks.md", block, f"""{text}

{time.perf_counter() - t:.0f} s wall.  {provenance(COMMAND + " --only " + part)}""")


def meshes() -> None:
    """docs/benchmarks.md: the jittered 10k drags on four meshes (bench/meshes.py)."""
    _table_part("meshes", "meshes", "meshes")


def pieces() -> None:
    """docs/benchmarks.md: the 10k point drags of Triangle-meshed pieces, two grab seeds
    each (bench/meshes.py PIECE_CASES)."""
    from bench.meshes import PIECE_CASES, PIECE_SEEDS

    _table_part("meshes", "pieces", "pieces",
                ("--cases", ",".join(PIECE_CASES),
                 "--seeds", ",".join(str(s) for s in PIECE_SEEDS)))


def sessions() -> None:
    """docs/benchmarks.md: user-like point-grab sessions on Triangle-meshed shapes
    through the Simulator's defaults, and their solves (bench/sessions.py)."""
    _table_part("sessions", "sessions", "sessions")


def large() -> None:
    """docs/benchmarks.md: solves on 20k and 30k sheets (bench/large_solve.py)."""
    _table_part("large_solve", "large-solve", "large")


def large_drag() -> None:
    """docs/benchmarks.md: the 100k point drag on the benchmark's mesh, every frame to
    1e-3, and its target (bench/meshes.py)."""
    from bench.cases import JITTER_SEED

    _table_part("meshes", "large-drag", "large-drag",
                ("--size", "100k", "--seeds", str(JITTER_SEED), "--cases", "point-drag"))


def large_shape() -> None:
    """docs/benchmarks.md: the shaped 98k-vertex cone's solve to 1e-6, three runs, and
    its target (bench/shape.py)."""
    _table_part("shape", "large-shape", "large-shape")


PARTS = {"shaping": shaping, "strain": strain, "pictures": pictures, "speed": speed,
         "bench": bench, "meshes": meshes, "pieces": pieces, "sessions": sessions,
         "large": large,
         "large-shape": large_shape,
         "large-drag": large_drag}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=sorted(PARTS), action="append",
                    help="regenerate only this part (repeatable)")
    args = ap.parse_args(argv)
    for name in args.only or PARTS:
        PARTS[name]()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Pictures of nets made by unfold, assembled by the scene runner (what
`python -m paperpbd unfold MODEL -o NET.obj --scene ASSEMBLE.json` then `run ASSEMBLE.json`
do): docs/images/unfold_*_net.png, assemble_*.png and assemble_icosahedron.gif; prints
vertices, pieces, the run's wall time (simulation only, as `run --metrics` reports it),
strain, seam gap, crease error and the largest distance from the model after a rigid fit
(in edge lengths).

    PYTHONPATH=src python docs/make_assembly_pictures.py
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "images"
SIZE = (480, 400)


def main():
    sys.path.insert(0, str(ROOT))
    from tests.test_assemble import rigid_fit
    from tests.test_unfold import bumpy_sphere, cube, icosahedron, octahedron

    from paperpbd.pattern.unfold import unfold_mesh, write_net
    from paperpbd.render.offscreen import (
        GifWriter,
        SheetView,
        auto_camera,
        make_plotter,
        save_png,
        scene_points,
        screenshot,
    )
    from paperpbd.render.view import View
    from paperpbd.scene import load_scene, run_scene

    view = View(window_size=SIZE, direction=(0.6, -1.0, 0.8))
    aspect = SIZE[0] / SIZE[1]

    def sheet(plotter, pattern, x):
        return SheetView(plotter, pattern.triangles, pattern.uv, x, None, pattern.rest, view,
                         pattern.size)

    def still(pattern, x, path):
        plotter = make_plotter(view)
        sv = sheet(plotter, pattern, x)
        sv.update(x)
        sv.set_camera(auto_camera(x, view, aspect))
        save_png(path, screenshot(plotter))
        plotter.close()

    solids = {"cube": cube, "octahedron": octahedron, "icosahedron": icosahedron,
              "bumpy_sphere": bumpy_sphere}
    for name, solid in solids.items():
        pts, fcs = solid()[:2]
        net = unfold_mesh(pts, fcs)
        with tempfile.TemporaryDirectory() as tmp:
            write_net(net, Path(tmp) / "net.obj", Path(tmp) / "assemble.json")
            scene = load_scene(Path(tmp) / "assemble.json")
        pattern = scene.pattern
        flat = np.column_stack([pattern.rest[:, :2], np.zeros(pattern.n_vertices)])
        still(pattern, flat, OUT / f"unfold_{name}_net.png")
        frames = []  # positions after every other frame, for the GIF
        on_frame = (lambda sim, frames=frames: frames.append(sim.positions.copy())
                    if sim.frames % 2 == 0 else None) if name == "icosahedron" else None
        run = run_scene(scene, on_frame=on_frame)
        x = run.sim.positions
        m = run.metrics()
        if frames:
            gif = GifWriter(OUT / f"assemble_{name}.gif", fps=20)
            plotter = make_plotter(view)
            sv = sheet(plotter, pattern, flat)
            box = scene_points(pattern.rest)
            box[:, 2] *= -0.8  # mountain folds: the model forms below the held face
            sv.set_camera(auto_camera(box, view, aspect))
            for p in [flat, *frames, x]:
                sv.update(p)
                gif.add(screenshot(plotter))
            plotter.close()
            gif.close()
        still(pattern, x, OUT / f"assemble_{name}.png")
        y = pts[net.model_vertex]
        edge = float(np.mean(scene.sheet.edge_rest_length))
        err = np.linalg.norm(rigid_fit(x, y) - y, axis=1).max() / edge
        print(f"{name}: {m['vertices']} net vertices, {m['pieces']} piece(s), "
              f"{m['frames']} frames, method {m['method']}, wall {m['wall_time']:.2f} s, "
              f"max strain {m['max_strain']:.2g}, seam gap {m['max_seam_gap'] / edge:.2g} "
              f"edges, crease error {m['max_crease_error_deg']:.2g} deg, "
              f"max distance from the model {err:.2g} edges")


if __name__ == "__main__":
    main()

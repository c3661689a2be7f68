"""Pictures of nets made by unfold, folded and zipped by the plain XPBD row driver of
tests/test_assemble.py (not yet the scene's solvers): docs/images/unfold_*_net.png,
assemble_*.png and assemble_icosahedron.gif; prints vertices, pieces, wall time and the
largest distance from the model after a rigid fit.

    PYTHONPATH=src python docs/make_assembly_pictures.py
"""

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "images"
SIZE = (480, 400)


def frames(points, faces, fold_frames=60, glue_frames=40, per_frame=20, final=2000):
    """Yield (net, positions) flat, after each fold and zip frame, and at the end."""
    from tests.test_assemble import sweep
    from tests.test_crease import stretch_rows

    from paperpbd.constraints.crease import crease_constraints
    from paperpbd.constraints.glue import seam_constraints, zip_activation
    from paperpbd.pattern.marks import Creases
    from paperpbd.pattern.unfold import unfold_mesh

    net = unfold_mesh(points, faces)
    pat = net.pattern
    creases = crease_constraints(pat)
    nf = len(net.flat_edges)
    flat = crease_constraints(pat, Creases(net.flat_edges, ["V"] * nf, np.zeros(nf),
                                           np.zeros(nf, np.int64)))
    glue = seam_constraints(pat)
    stretch = stretch_rows(pat)[0]
    x = np.column_stack([pat.rest, np.zeros(pat.n_vertices)])
    inv = np.ones(pat.n_vertices)
    inv[np.unique(pat.triangles[net.triangle_face == net.triangle_face[0]])] = 0.0

    def frame(fold_target, activation, iterations):
        for _ in range(iterations):
            sweep(creases, x, inv, fold_target)
            sweep(flat, x, inv, flat.target)
            sweep(glue, x, inv, activation)
            sweep(stretch, x, inv, stretch.target, 3)

    yield net, x
    for f in range(1, fold_frames + 1):
        frame(creases.target * f / fold_frames, np.zeros(len(glue)), per_frame)
        yield net, x
    for f in range(1, glue_frames + 1):
        frame(creases.target, zip_activation(glue, f / glue_frames), per_frame)
        yield net, x
    frame(creases.target, np.ones(len(glue)), final)
    yield net, x


def main():
    sys.path.insert(0, str(ROOT))
    from tests.test_assemble import rigid_fit
    from tests.test_unfold import bumpy_sphere, cube, icosahedron, octahedron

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

    view = View(window_size=SIZE, direction=(0.6, -1.0, 0.8))
    aspect = SIZE[0] / SIZE[1]

    def sheet(plotter, net, x):
        p = net.pattern
        return SheetView(plotter, p.triangles, p.uv, x, None, p.rest, view, p.size)

    def still(net, x, path):
        plotter = make_plotter(view)
        sv = sheet(plotter, net, x)
        sv.update(x)
        sv.set_camera(auto_camera(x, view, aspect))
        save_png(path, screenshot(plotter))
        plotter.close()

    solids = {"cube": cube, "octahedron": octahedron, "icosahedron": icosahedron,
              "bumpy_sphere": bumpy_sphere}
    for name, solid in solids.items():
        pts, fcs = solid()[:2]
        start = time.time()
        kw = {"final": 40000} if name == "bumpy_sphere" else {}
        gif = GifWriter(OUT / f"assemble_{name}.gif", fps=20) if name == "icosahedron" else None
        plotter = sv = None
        for k, (net, x) in enumerate(frames(pts, fcs, **kw)):
            if k == 0:
                still(net, x, OUT / f"unfold_{name}_net.png")
            if gif is not None and k % 2 == 0:
                if plotter is None:
                    plotter = make_plotter(view)
                    sv = sheet(plotter, net, x)
                    box = scene_points(net.pattern.rest)
                    box[:, 2] *= -0.8  # mountain folds: the model forms below the held face
                    sv.set_camera(auto_camera(box, view, aspect))
                sv.update(x)
                gif.add(screenshot(plotter))
        wall = time.time() - start
        if gif is not None:
            plotter.close()
            gif.close()
        still(net, x, OUT / f"assemble_{name}.png")
        y = pts[net.model_vertex]
        err = np.linalg.norm(rigid_fit(x, y) - y, axis=1).max()
        print(f"{name}: {net.pattern.n_vertices} net vertices, {net.n_pieces} piece(s), "
              f"{wall:.2f} s (with pictures), max distance from the model {err:.2g}")


if __name__ == "__main__":
    main()

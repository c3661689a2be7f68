"""Cut a closed 3D model (any meshio format; polygons are fan-triangulated) into a flat
net: a spanning tree of faces folded along the longest edges, split into several pieces
where one would overlap itself.  Writes the net (OBJ or another mesh format), its creases
and seams beside it (NET.marks.json, read back by every paperpbd command), and with
--scene a scene that folds every crease to the model's dihedral angle and zips every
seam: `python -m paperpbd run ASSEMBLE.json -o OUT.vtu` assembles the model."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", type=Path, help="closed triangle or polygon mesh (OBJ, PLY, STL, ...)")
    p.add_argument("-o", "--output", type=Path, required=True, help="net mesh to write (.obj)")
    p.add_argument("--scene", type=Path, help="assembly scene JSON to write")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def run(args: argparse.Namespace) -> int:
    from paperpbd.cli.outputs import Out, check_outputs
    from paperpbd.pattern.marksfile import marks_path
    from paperpbd.pattern.unfold import read_model, unfold_mesh, write_net

    check_outputs([Out("-o", args.output),
                   Out("-o (its creases and seams)", marks_path(args.output)),
                   Out("--scene", args.scene)],
                  [("the input model", args.model)])
    points, faces = read_model(args.model)
    net = unfold_mesh(points, faces, source=str(args.model))
    written = write_net(net, args.output, args.scene)
    if not args.quiet:
        pat = net.pattern
        print(f"{args.model}: {len(points)} vertices, {len(faces)} faces -> net of "
              f"{net.n_pieces} piece(s), {pat.n_vertices} vertices, {pat.n_triangles} "
              f"triangles, {len(pat.creases)} creases, {len(pat.seams)} seams")
        for w in written:
            print(f"  wrote {w}")
    return 0

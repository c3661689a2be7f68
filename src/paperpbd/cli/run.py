"""Run a scene file: play its steps and write the final mesh (format from the extension,
point data 'rest' and 'uv') and a metrics JSON.  A progress bar (frames, max strain, time
left) is drawn on stderr when it is a terminal."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from paperpbd.cli.options import positive_int
from paperpbd.cli.outputs import Out, Outputs, check_outputs
from paperpbd.errors import PaperpbdError
from paperpbd.pattern.io import MESH_OUTPUT_EXTENSIONS, atomic_write, write_mesh
from paperpbd.scene import load_scene, run_scene
from paperpbd.solvers import METHOD_NAMES


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", type=Path, help="scene JSON file")
    p.add_argument("-o", "--output", type=Path,
                   help=f"final mesh ({', '.join(MESH_OUTPUT_EXTENSIONS)})")
    p.add_argument("--metrics", type=Path, help="metrics JSON file")
    p.add_argument("--state", type=Path,
                   help="save the final state (positions, grabs, targets) to this .npz file")
    p.add_argument("--method", choices=METHOD_NAMES, help="override the scene's solver method")
    p.add_argument("--iterations", type=positive_int,
                   help="override the per-frame iteration budget (>= 1)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bar, print nothing on success")


def scene_inputs(scene, scene_path: Path) -> list[tuple[str, Path | None]]:
    """(what, path) of every file a scene reads: the scene, its pattern, the texture it
    names (or the pattern's own)."""
    inputs: list[tuple[str, Path | None]] = [("the scene", scene_path)]
    if isinstance(scene.raw.get("pattern"), str):
        pattern = scene_path.parent / scene.raw["pattern"]
        inputs.append(("the scene's pattern", pattern))
        if pattern.suffix.lower() == ".obj":
            inputs.append(("the pattern's material", pattern.with_suffix(".mtl")))
    if isinstance(scene.raw.get("texture"), str):
        inputs.append(("the scene's texture", scene_path.parent / scene.raw["texture"]))
    if scene.pattern.texture is not None:
        inputs.append(("the pattern's texture", Path(scene.pattern.texture)))
    return inputs


def print_pattern_notes(scene) -> None:
    """What the pattern's reader went past (skipped elements, lines that meet at a small
    angle), before a scene plays: a note can explain a slow or crumpled fold."""
    for note in scene.pattern.notes:
        print(f"  note: {scene.pattern.source}: {note}")


#: a result stretched past this (max strain), with no solve step to say why, gets a
#: warning: paper does not stretch by a percent
STRETCHED = 1e-2


def run(args: argparse.Namespace) -> int:
    from paperpbd.progress import FrameBar

    scene = load_scene(args.scene)
    check_outputs([Out("-o", args.output), Out("--metrics", args.metrics),
                   Out("--state", args.state)], scene_inputs(scene, args.scene))
    if args.state is not None and args.state.suffix.lower() != ".npz":
        raise PaperpbdError(f"{args.state}: states are saved as .npz; use a .npz name")
    if args.output is not None and args.output.suffix.lower() not in MESH_OUTPUT_EXTENSIONS:
        raise PaperpbdError(f"{args.output}: cannot write mesh format "
                            f"'{args.output.suffix or '(none)'}'; valid extensions: "
                            f"{', '.join(MESH_OUTPUT_EXTENSIONS)}")
    if not args.quiet:
        print_pattern_notes(scene)
    if args.method:
        scene.method = args.method
    if args.iterations is not None:
        scene.iterations = args.iterations
    with FrameBar(scene, enabled=not args.quiet) as bar:
        result = run_scene(scene, on_frame=bar)
    metrics = result.metrics()
    with Outputs() as outs:  # the mesh, the state and the metrics, all or none
        if args.output is not None:
            write_mesh(outs.path(args.output), scene.pattern, result.sim.positions)
        if args.state is not None:
            result.sim.save(outs.path(args.state))
        if args.metrics is not None:
            atomic_write(outs.path(args.metrics),
                         lambda tmp: tmp.write_text(json.dumps(metrics, indent=2) + "\n"))
    if not args.quiet:
        print(f"{scene.source}: {metrics['vertices']} vertices, {metrics['frames']} frames, "
              f"method {metrics['method']}: max strain {metrics['max_strain']:.3g}, "
              f"rms {metrics['rms_strain']:.3g}, max residual {metrics['max_residual']:.3g}, "
              f"{metrics['iterations']} iterations in {metrics['wall_time']:.3f} s")
        if metrics["creases"] or metrics["seams"]:
            print(f"  {metrics['pieces']} piece(s), {metrics['creases']} crease edges "
                  f"(largest angle error {metrics['max_crease_error_deg']:.3g} deg), "
                  f"{metrics['seams']} seam(s) (largest gap {metrics['max_seam_gap']:.3g})")
        taut = metrics["taut_grabs"]
        if taut and not any(s.get("taut_grabs") for s in metrics["solves"]):  # said there
            print(f"  note: the grabbed vertices {taut[:5]}{' ...' if len(taut) > 5 else ''} "
                  "are held short of their targets (the residual above): they are asked "
                  "to be farther apart than the paper between them allows")
        if metrics["frames_relaid"]:
            print(f"  note: {metrics['frames_relaid']} frame(s) laid a crumpled patch again "
                  "smooth where Gauss-Newton crawled through a knot of folds")
        for s in metrics["solves"]:
            if s["relaid_vertices"]:
                print(f"  note: a solve stopped on a crumpled patch and laid its "
                      f"{s['relaid_vertices']} vertices again smooth, then went on (a knot "
                      "of folds is a local minimum of the stretch)")
            if not s["converged"]:
                print(f"  warning: a solve stopped after {s['iterations']} iterations at "
                      f"{s['residual']:.3g}, above its tolerance {s['tolerance']:g}: "
                      f"{s['reason']}")
        if metrics["max_strain"] > STRETCHED and not metrics["solves"]:
            print(f"  warning: the sheet ends stretched (max strain {metrics['max_strain']:.3g}"
                  f", more than {STRETCHED:g}): its last frames did not converge; end the "
                  "scene with a solve step, which converges or says why not")
        for out in (args.output, args.state, args.metrics):
            if out is not None:
                print(f"  wrote {out}")
    return 0

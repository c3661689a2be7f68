"""Run a scene file: play its steps and write the final mesh (format from the extension,
point data 'rest' and 'uv') and a metrics JSON."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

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
    p.add_argument("--iterations", type=int, help="override the per-frame iteration budget")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def check_outputs_safe(outputs: list[Path | None], inputs: list[Path]) -> None:
    """No command overwrites its own input."""
    ins = {p.resolve() for p in inputs if p is not None}
    for out in outputs:
        if out is not None and out.resolve() in ins:
            raise PaperpbdError(f"{out}: refusing to overwrite an input file")


def run(args: argparse.Namespace) -> int:
    scene = load_scene(args.scene)
    inputs = [args.scene]
    if isinstance(scene.raw.get("pattern"), str):
        inputs.append(args.scene.parent / scene.raw["pattern"])
    check_outputs_safe([args.output, args.metrics, args.state], inputs)
    if args.state is not None and args.state.suffix.lower() != ".npz":
        raise PaperpbdError(f"{args.state}: states are saved as .npz; use a .npz name")
    if args.output is not None and args.output.suffix.lower() not in MESH_OUTPUT_EXTENSIONS:
        raise PaperpbdError(f"{args.output}: cannot write mesh format "
                            f"'{args.output.suffix or '(none)'}'; valid extensions: "
                            f"{', '.join(MESH_OUTPUT_EXTENSIONS)}")
    if args.method:
        scene.method = args.method
    if args.iterations:
        scene.iterations = args.iterations
    result = run_scene(scene)
    metrics = result.metrics()
    if args.output is not None:
        write_mesh(args.output, scene.pattern, result.sim.positions)
    if args.state is not None:
        result.sim.save(args.state)
    if args.metrics is not None:
        atomic_write(args.metrics,
                     lambda tmp: tmp.write_text(json.dumps(metrics, indent=2) + "\n"))
    if not args.quiet:
        print(f"{scene.source}: {metrics['vertices']} vertices, {metrics['frames']} frames, "
              f"method {metrics['method']}: max strain {metrics['max_strain']:.3g}, "
              f"rms {metrics['rms_strain']:.3g}, max residual {metrics['max_residual']:.3g}, "
              f"{metrics['iterations']} iterations in {metrics['wall_time']:.3f} s")
        for s in metrics["solves"]:
            if not s["converged"]:
                print(f"  warning: a solve stopped at {s['iterations']} iterations with max strain "
                      f"{s['max_strain']:.3g} above its tolerance {s['tolerance']:g}")
        if args.output is not None:
            print(f"  wrote {args.output}")
    return 0

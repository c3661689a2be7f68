"""Render one picture (PNG) of a scene, a pattern file or a result mesh, off-screen.

A scene is played to its end and its final state is shown, grabbed vertices as handles
(--flat: the pattern before any step).  A mesh file written by `paperpbd run` carries
point data 'rest' and 'uv', so the texture (--texture) maps and the strain map works; a
flat mesh file is shown as a pattern."""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

from paperpbd.cli.outputs import Out, Outputs, check_outputs
from paperpbd.errors import PaperpbdError

#: the largest image side (VTK's off-screen buffers; 100000 x 100000 aborted the process)
MAX_SIDE = 8192


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(t) for t in text.lower().split("x"))
        if not (16 <= w <= MAX_SIDE and 16 <= h <= MAX_SIDE):
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT like 800x600, each 16 to "
                                         f"{MAX_SIDE} pixels, got {text!r}") from None
    return w, h


def _vec3(text: str) -> tuple[float, float, float]:
    try:
        v = tuple(float(t) for t in text.split(","))
        if len(v) != 3 or not any(v) or not all(math.isfinite(t) for t in v):
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a finite non-zero vector dx,dy,dz, "
                                         f"got {text!r}") from None
    return v


def add_view_args(p: argparse.ArgumentParser) -> None:
    """Options that override the scene's "view" section (shared with `interactive`)."""
    p.add_argument("--strain", action="store_true", help="colour by edge strain (log scale)")
    p.add_argument("--size", type=_size, metavar="WxH", help="image size in pixels")
    p.add_argument("--direction", type=_vec3, metavar="DX,DY,DZ",
                   help="automatic camera: direction from the sheet towards the eye")
    p.add_argument("--multi-samples", type=int, choices=range(0, 17), metavar="N",
                   help="anti-aliasing samples (0: none, faster on software rendering)")
    p.add_argument("--flat-shading", action="store_true",
                   help="one normal a triangle (shows the mesh) instead of smooth shading")


def view_with_args(view, args: argparse.Namespace):
    """The view with the command-line overrides applied."""
    changes = {}
    if args.strain:
        changes["strain"] = True
    if args.size:
        changes["window_size"] = args.size
    if args.multi_samples is not None:
        changes["multi_samples"] = args.multi_samples
    if getattr(args, "flat_shading", False):
        changes["shading"] = "flat"
    if args.direction:
        changes["direction"] = args.direction
        changes["camera"] = None
    return dataclasses.replace(view, **changes)


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", type=Path, help="scene JSON, pattern file or result mesh")
    p.add_argument("-o", "--output", type=Path, required=True, help="PNG to write")
    p.add_argument("--flat", action="store_true", help="a scene: show the pattern before any step")
    p.add_argument("--texture", type=Path, help="texture image for a mesh file")
    add_view_args(p)
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def run(args: argparse.Namespace) -> int:
    from paperpbd.render.offscreen import (
        picture_of_pattern,
        read_sheet_mesh,
        render_still,
        save_png,
        scene_view,
    )
    from paperpbd.render.view import View

    if args.output.suffix.lower() != ".png":
        raise PaperpbdError(f"{args.output}: renders are written as PNG; use a .png name")
    inputs = [("the input", args.input), ("--texture", args.texture)]
    if args.texture is not None:
        from paperpbd.pattern.io import check_texture

        check_texture(args.texture, "--texture")
    scene = None
    if args.input.suffix.lower() == ".json":
        from paperpbd.cli.run import scene_inputs
        from paperpbd.scene import load_scene

        scene = load_scene(args.input)
        inputs += scene_inputs(scene, args.input)
    elif args.input.suffix.lower() == ".obj":
        inputs.append(("the pattern's material", args.input.with_suffix(".mtl")))
    check_outputs([Out("-o", args.output)], inputs)
    if scene is not None:
        from paperpbd.scene import run_scene

        view = view_with_args(scene_view(scene), args)
        if args.flat:
            picture = picture_of_pattern(scene.pattern)
        else:
            sim = run_scene(scene).sim
            picture = picture_of_pattern(scene.pattern, sim.positions, sim.control.grabbed)
    else:
        view = view_with_args(View(), args)
        picture = read_sheet_mesh(args.input, args.texture)
        if picture.texture is not None:  # the texture an OBJ's material names
            check_outputs([Out("-o", args.output)], [("the pattern's texture", picture.texture)])
    img = render_still(picture, view)
    with Outputs() as outs:
        save_png(outs.path(args.output), img)
    if not args.quiet:
        what = "strain map" if view.strain and picture.rest is not None else (
            f"texture {picture.texture}" if picture.texture else "no texture")
        print(f"{args.input}: {len(picture.positions)} vertices, {what} -> wrote {args.output}")
        if view.strain and picture.rest is None:
            print("  note: the mesh has no 'rest' point data, so no strain map was drawn")
    return 0

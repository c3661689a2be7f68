"""Play a scene interactively: with a display, a window where the scene's steps play and
then the handles can be dragged (keys: m shaping mode free/cylinder/cone, r release the
selected point, s save the current state, h help).  Without a display, or with
--offscreen, the scene's steps are played frame by frame exactly as the window would show
them, writing PNG screenshots (--screenshots DIR, every --every K frames) and/or a GIF."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from paperpbd.cli.options import positive_float, positive_int
from paperpbd.cli.outputs import Out, check_outputs
from paperpbd.cli.render import add_view_args, view_with_args
from paperpbd.errors import PaperpbdError


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", type=Path, help="scene JSON file")
    p.add_argument("--offscreen", action="store_true",
                   help="no window: play the steps and write frames")
    p.add_argument("--screenshots", type=Path, metavar="DIR",
                   help="write frame_00000.png ... into DIR")
    p.add_argument("--every", type=positive_int, default=1, metavar="K",
                   help="write every K-th frame (the first and last always)")
    p.add_argument("--gif", type=Path, metavar="FILE", help="write an animated GIF")
    p.add_argument("--fps", type=positive_float, default=15.0, help="GIF frame rate")
    p.add_argument("--gif-width", type=positive_int, metavar="PX",
                   help="scale GIF frames down to this width (smaller files)")
    p.add_argument("--no-fit-camera", dest="fit_camera", action="store_false",
                   help="off-screen: frame the flat pattern's box raised by half its size, "
                        "instead of playing the scene once first and fixing the camera on the "
                        "box around all its frames (the default, unless the view names a camera)")
    p.add_argument("--fit-camera", dest="fit_camera", action="store_true",
                   help=argparse.SUPPRESS)  # the default now; kept so old commands still work
    p.add_argument("--save", type=Path, metavar="MESH",
                   help="where the window's s key saves the state (default: SCENE_state.vtu in the "
                        "current folder, so bundled scenes' folders stay clean)")
    p.add_argument("--method", help="override the scene's solver method")
    p.add_argument("--iterations", type=positive_int,
                   help="override the per-frame iteration budget (>= 1)")
    add_view_args(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(fit_camera=True)


def run(args: argparse.Namespace) -> int:
    from paperpbd.scene import load_scene
    from paperpbd.solvers import METHOD_NAMES

    if args.gif is not None and args.gif.suffix.lower() != ".gif":
        raise PaperpbdError(f"{args.gif}: --gif needs a .gif file name")
    if args.method is not None and args.method not in METHOD_NAMES:
        raise PaperpbdError(f"--method {args.method!r} is not one of {', '.join(METHOD_NAMES)}")
    scene = load_scene(args.scene)
    from paperpbd.cli.run import print_pattern_notes, scene_inputs

    save = args.save or Path(args.scene.stem + "_state.vtu")
    check_outputs([Out("--screenshots", args.screenshots, folder=True), Out("--gif", args.gif),
                   Out("--save", save if not _will_be_offscreen(args) else args.save)],
                  scene_inputs(scene, args.scene))
    if not args.quiet:
        print_pattern_notes(scene)
    if args.method:
        scene.method = args.method
    if args.iterations is not None:
        scene.iterations = args.iterations
    from paperpbd.render.offscreen import scene_view

    view = view_with_args(scene_view(scene), args)
    offscreen = args.offscreen
    if _will_be_offscreen(args) and not offscreen:
        print("paperpbd: no display (DISPLAY is unset): playing the scene off-screen",
              file=sys.stderr)
        offscreen = True
    if offscreen:
        return _offscreen(scene, view, args)
    from paperpbd.render.window import LiveWindow

    LiveWindow(scene, view, save_path=save).show()
    return 0


def _will_be_offscreen(args) -> bool:
    return args.offscreen or (not os.environ.get("DISPLAY") and sys.platform.startswith("linux"))


def _offscreen(scene, view, args) -> int:
    from paperpbd.cli.outputs import Outputs
    from paperpbd.render.offscreen import play_scene

    if args.screenshots is None and args.gif is None and not args.quiet:
        print("paperpbd: note: neither --screenshots nor --gif given; frames are rendered but "
              "not written", file=sys.stderr)
    with Outputs() as outs:  # the screenshots and the GIF appear together, or not at all
        stats = play_scene(scene,
                           None if args.screenshots is None else outs.folder(args.screenshots),
                           args.every, None if args.gif is None else outs.path(args.gif),
                           args.fps, args.gif_width, progress=not args.quiet, view=view,
                           fit=args.fit_camera)
    if not args.quiet:
        m = stats.metrics
        print(f"{scene.source}: {stats.frames} frames ({m['vertices']} vertices, method "
              f"{m['method']}): solve {stats.solve_time:.3f} s ({stats.solve_fps:.1f} frames/s), "
              f"render {stats.render_time:.3f} s ({stats.render_fps:.1f} frames/s), "
              f"{stats.frames_written} pictures; final max strain {m['max_strain']:.3g}")
        if args.screenshots is not None:
            print(f"  wrote {args.screenshots}/frame_*.png")
        if args.gif is not None:
            print(f"  wrote {args.gif}")
    return 0

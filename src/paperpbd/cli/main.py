"""argparse entry point; each subcommand module has add_args(parser) and run(args) -> int."""

from __future__ import annotations

import argparse
import importlib
import sys

from paperpbd.cli.options import OneLineParser
from paperpbd.errors import PaperpbdError

#: subcommand -> (module, one-line help)
SUBCOMMANDS = {
    "run": ("paperpbd.cli.run", "run a scene and write the final mesh and metrics"),
    "info": ("paperpbd.cli.info", "describe a pattern: size, pieces, boundary loops, problems"),
    "bench": ("paperpbd.cli.bench", "benchmark: speed against error, every method side by side"),
    "interactive": ("paperpbd.cli.interactive", "play a scene live, or off-screen to PNG/GIF"),
    "render": ("paperpbd.cli.render", "render one picture of a scene, pattern or result mesh"),
    "mesh": ("paperpbd.cli.mesh", "make a textured pattern from an image (Delaunay + cut-out)"),
    "unfold": ("paperpbd.cli.unfold", "cut a 3D model into a flat net and its assembly scene"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="paperpbd",
        description="Papercraft assembly simulator: flat patterns that bend like real paper.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module, helptext) in SUBCOMMANDS.items():
        mod = importlib.import_module(module)
        p = sub.add_parser(name, help=helptext, description=(mod.__doc__ or helptext).strip())
        mod.add_args(p)
        p.set_defaults(handler=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # a usage error (one line, status 2) or --help (status 0)
        return int(exc.code or 0)
    try:
        return int(args.handler(args) or 0)
    except PaperpbdError as exc:
        print(f"paperpbd: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into head: stop quietly
        sys.stderr.close()
        return 141
    except OSError as exc:  # a file that could not be read or written (no space left, ...)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"paperpbd: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except MemoryError as exc:
        print(f"paperpbd: error: out of memory ({exc or 'allocation failed'}); try a "
              "smaller pattern, a coarser spacing or a smaller image", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("paperpbd: interrupted; nothing was written (earlier outputs are as they were)",
              file=sys.stderr)
        return 130

"""Make a pattern from a texture image (paper section 2): Delaunay-triangulate the points
given on the image (a CSV of x,y pixel coordinates, y down), remove the triangles listed
with --delete and, automatically, those outside the shape (from the image's alpha channel
or its background colour), and write an OBJ whose UVs map the image (with an MTL file
naming it, so the pattern loads with its texture).  Without --points, points are placed
automatically: the outline from the image plus interior points at --spacing."""

from __future__ import annotations

import argparse
from pathlib import Path

from paperpbd.cli.options import nonnegative_float, positive_float
from paperpbd.errors import PaperpbdError


def _colour(text: str) -> tuple[int, int, int]:
    parts = text.replace("#", "").strip()
    try:
        if "," in parts:
            rgb = tuple(int(p) for p in parts.split(","))
        elif len(parts) == 6:
            rgb = tuple(int(parts[i:i + 2], 16) for i in (0, 2, 4))
        else:
            raise ValueError
        if len(rgb) != 3 or not all(0 <= c <= 255 for c in rgb):
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected R,G,B (0..255) or a hex colour like ffffff, got {text!r}") from None
    return rgb


def _width(text: str) -> tuple[float, str]:
    import re

    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*([A-Za-z]*)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"expected a width like 1.5 or 210mm, got {text!r}")
    from paperpbd.pattern.pattern import LENGTH_UNITS

    if m.group(2) and m.group(2) not in LENGTH_UNITS:
        raise argparse.ArgumentTypeError(f"unknown unit {m.group(2)!r} in {text!r} (known: "
                                         f"{', '.join(LENGTH_UNITS)}, or none)")
    return float(m.group(1)), m.group(2)


def _indices(text: str) -> list[int]:
    try:
        return [int(t) for t in text.replace(" ", ",").split(",") if t]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected triangle indices like 3,17,20, got {text!r}") from None


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("image", type=Path, help="texture image (PNG with alpha, or any image)")
    p.add_argument("-o", "--output", type=Path, required=True, help="pattern OBJ to write")
    p.add_argument("--points", type=Path,
                   help="CSV of x,y pixel coordinates (x right, y down); default: automatic")
    p.add_argument("--delete", type=_indices, action="append", default=[], metavar="I,J,...",
                   help="Delaunay triangles to remove (numbers as in --preview); repeatable")
    p.add_argument("--spacing", type=positive_float,
                   help="automatic point spacing in pixels (default: longer side / 24)")
    p.add_argument("--background", type=_colour, metavar="R,G,B",
                   help="background colour (default: alpha channel, else the border colour)")
    p.add_argument("--tolerance", type=nonnegative_float, default=40,
                   help="colour distance (0..255) that counts as different from the background")
    p.add_argument("--width", type=_width, default=(1.0, ""), metavar="W[UNIT]",
                   help="width of the image in pattern units, optionally with a unit kept in "
                   "the pattern, e.g. 210mm (default 1)")
    p.add_argument("--line-art", choices=("auto", "yes", "no"), default="auto",
                   help="mesh the paper inside the outermost ink outline of a line drawing "
                   "(dark lines on a light background) instead of the ink (default: auto)")
    p.add_argument("--keep-outside", action="store_true",
                   help="do not remove triangles outside the shape automatically")
    p.add_argument("--preview", type=Path,
                   help="PNG of the triangulation over the image, triangles numbered")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def _check_side_files(obj: Path, sides: list[Path | None]) -> None:
    """The files written beside the OBJ (its MTL, its texture) were not named by the
    user: one that exists is replaced only when it is this OBJ's own from an earlier
    run (the OBJ names the MTL, the MTL the texture); any other file of that name is
    the user's, and the command refuses rather than overwrite it."""
    def names(path: Path, key: str) -> set[str]:
        try:
            text = path.read_text(errors="replace")
        except OSError:
            return set()
        return {line.split(None, 1)[1].strip() for line in text.splitlines()
                if line.startswith(key + " ") and len(line.split(None, 1)) == 2}

    mtl = obj.with_suffix(".mtl")
    owned = {mtl.name} & names(obj, "mtllib") if obj.is_file() else set()
    if owned and mtl.is_file():
        owned |= names(mtl, "map_Kd")
    for side in sides:
        if side is not None and side.exists() and side.name not in owned:
            raise PaperpbdError(
                f"{side}: exists and is not {obj.name}'s own from an earlier run (written "
                f"beside -o {obj.name}, it would be overwritten); move it or give -o "
                "another name")


def run(args: argparse.Namespace) -> int:
    from paperpbd.cli.outputs import Out, Outputs, check_outputs
    from paperpbd.pattern.image import mesh_from_image, preview, read_points_csv, write_textured_obj

    if args.image.suffix.lower() in (".svg", ".fold"):
        return _mesh_drawing(args)

    if args.output.suffix.lower() != ".obj":
        raise PaperpbdError(f"{args.output}: the pattern is written as OBJ; use a .obj name")
    check_outputs([Out("-o", args.output),
                   Out("-o (its material)", args.output.with_suffix(".mtl")),
                   Out("--preview", args.preview)],
                  [("the image", args.image), ("--points", args.points)])
    _check_side_files(args.output, [args.output.with_suffix(".mtl")])
    width, units = args.width
    if width <= 0:
        raise PaperpbdError(f"--width must be > 0, got {width}")
    points = read_points_csv(args.points) if args.points is not None else None
    delete = [i for group in args.delete for i in group]
    result = mesh_from_image(args.image, points, delete, args.spacing, args.background,
                             args.tolerance, width, auto_remove=not args.keep_outside,
                             line_art={"auto": None, "yes": True, "no": False}[args.line_art],
                             units=units)
    with Outputs() as outs:  # the OBJ, its MTL and the preview, all or none
        staged = outs.path(args.output)
        outs.path(args.output.with_suffix(".mtl"))
        write_textured_obj(staged, _texture_seen_from(result.pattern, staged, args.output))
        if args.preview is not None:
            preview(outs.path(args.preview), result)
    if not args.quiet:
        pat = result.pattern
        print(f"{args.image}: {len(result.points)} points, {len(result.delaunay)} Delaunay "
              f"triangles -> {pat.n_vertices} vertices, {pat.n_triangles} triangles, "
              f"area {pat.area():.4g}{' ' + pat.units + '^2' if pat.units else ''}")
        for note in result.notes:
            print(f"  {note}")
        print(f"  wrote {args.output} (+ {args.output.with_suffix('.mtl').name})")
        if args.preview is not None:
            print(f"  wrote {args.preview}")
    return 0


def _mesh_drawing(args: argparse.Namespace) -> int:
    """An SVG or FOLD drawing: the quality mesh of its lines as OBJ (spacing in drawing
    units), with the drawing rendered as its texture (SVG)."""
    import dataclasses

    from paperpbd.pattern.image import write_textured_obj
    from paperpbd.pattern.io import load_pattern

    if args.points is not None or args.delete or args.preview is not None:
        raise PaperpbdError(f"{args.image}: --points, --delete and --preview apply to images; "
                            "a drawing is meshed from its lines")
    if args.output.suffix.lower() != ".obj":
        raise PaperpbdError(f"{args.output}: the pattern is written as OBJ; use a .obj name")
    from paperpbd.cli.outputs import Out, Outputs, check_outputs

    is_svg = args.image.suffix.lower() == ".svg"
    png = args.output.with_suffix(".png") if is_svg else None
    check_outputs([Out("-o", args.output),
                   Out("-o (its material)", args.output.with_suffix(".mtl")),
                   Out("-o (its texture, the drawing)", png)],
                  [("the drawing", args.image)])
    _check_side_files(args.output, [args.output.with_suffix(".mtl"), png])
    opts = {} if args.spacing is None else {"spacing": args.spacing}
    texture = None
    with Outputs() as outs:  # the OBJ, its MTL and the drawing's picture, all or none
        staged = outs.path(args.output)
        outs.path(args.output.with_suffix(".mtl"))
        if is_svg:
            from paperpbd.pattern.svg import layout_svg, render_drawing

            layout, drawing = layout_svg(args.image, **opts)
            render_drawing(drawing, outs.path(png))
            texture = png
            pattern = dataclasses.replace(layout.pattern, texture=png)
        else:
            pattern = load_pattern(args.image, **opts)
        write_textured_obj(staged, _texture_seen_from(pattern, staged, args.output))
    if not args.quiet:
        u = f" {pattern.units}" if pattern.units else ""
        print(f"{args.image}: {pattern.n_vertices} vertices, {pattern.n_triangles} triangles, "
              f"area {pattern.area():.4g}{u + '^2' if u else ''}, {len(pattern.creases)} crease "
              f"edges, {len(pattern.seams)} seams")
        print(f"  wrote {args.output}" + (f" (+ {args.output.with_suffix('.mtl').name}, "
                                          f"{texture.name})" if texture else ""))
        print("  (the OBJ keeps no creases or seams: use the drawing itself as a scene's "
              "pattern, and this PNG as its texture)")
    return 0


def _texture_seen_from(pattern, staged, final):
    """The pattern with its texture path moved so that, written from the staging folder
    ``staged.parent``, the MTL names the texture as seen from ``final.parent`` (where the
    OBJ ends up): ``write_textured_obj`` writes the texture relative to its own folder."""
    import dataclasses
    import os

    if pattern.texture is None:
        return pattern
    rel = os.path.relpath(Path(pattern.texture).resolve(), Path(final).parent.resolve())
    return dataclasses.replace(pattern, texture=Path(staged).parent / rel)

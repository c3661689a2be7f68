"""Draw the gallery's nets with known geometry (run from the repository root):

    PYTHONPATH=src python assets/gallery/make_gallery.py [--textures] [--picture]

Writes the SVGs next to this script; --textures the drawings as PNG (the scenes'
textures); --picture also meshes them and draws gallery.png
(mesh grey, mountain folds red, valley blue, outline black, cuts green, seams orange,
the drawing as drawn dotted: glue tabs that were cut off show there).
Every coordinate is computed here, so tests and scenes can rely on the exact geometry.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
MOUNTAIN = 'stroke="#000" stroke-width="0.3" fill="none" stroke-dasharray="4 1 1 1"'
VALLEY = 'stroke="#000" stroke-width="0.3" fill="none" stroke-dasharray="2 1"'
CUT = 'stroke="#000" stroke-width="0.4" fill="none"'


def svg(width, height, body, units="mm"):
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:g}{units}" '
            f'height="{height:g}{units}" viewBox="0 0 {width:g} {height:g}">\n{body}</svg>\n')


def path(d, style, ident):
    return f'<path id="{ident}" d="{d}" {style}/>\n'


def poly(pts, closed=True):
    d = "M" + " L".join(f"{x:.15g},{y:.15g}" for x, y in pts)
    return d + (" Z" if closed else "")


def label(text, x, y, size=4):
    return (f'<text x="{x:.15g}" y="{y:.15g}" font-size="{size}" text-anchor="middle" '
            f'font-family="sans-serif">{text}</text>\n')


def edge_label(text, a, b, inside, off=4.0):
    """A label beside edge a-b, ``off`` mm towards the point ``inside``."""
    mx, my = (a[0] + b[0]) / 2, (a[1] + b[1]) / 2
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = math.hypot(dx, dy)
    nx, ny = -dy / n, dx / n
    if (inside[0] - mx) * nx + (inside[1] - my) * ny < 0:
        nx, ny = -nx, -ny
    return label(text, mx + off * nx, my + off * ny + 1.4)


def cube_net(s=40.0, m=10.0, tab=0.0):
    """A cube net (cross), mountain folds (print outside), 7 numbered glue seams; with
    ``tab`` > 0 a glue tab that deep (45 degree sides) on the first edge of each pair."""
    cells = {"A": (1, 0), "B": (0, 1), "C": (1, 1), "D": (2, 1), "E": (3, 1), "F": (1, 2)}

    def corner(c, i, j):
        x, y = cells[c]
        return (m + (x + i) * s, m + (y + j) * s)

    # free edges that meet on the cube: (face, edge) pairs
    def edge(c, side):
        return {"top": (corner(c, 0, 0), corner(c, 1, 0)),
                "bottom": (corner(c, 0, 1), corner(c, 1, 1)),
                "left": (corner(c, 0, 0), corner(c, 0, 1)),
                "right": (corner(c, 1, 0), corner(c, 1, 1))}[side]

    seams = [(("A", "left"), ("B", "top")), (("A", "right"), ("D", "top")),
             (("A", "top"), ("E", "top")), (("B", "left"), ("E", "right")),
             (("B", "bottom"), ("F", "left")), (("D", "bottom"), ("F", "right")),
             (("E", "bottom"), ("F", "bottom"))]
    outline = [corner("A", 0, 0), corner("A", 1, 0), corner("A", 1, 1), corner("D", 1, 0),
               corner("E", 1, 0), corner("E", 1, 1), corner("D", 1, 1), corner("F", 1, 0),
               corner("F", 1, 1), corner("F", 0, 1), corner("F", 0, 0), corner("B", 1, 1),
               corner("B", 0, 1), corner("B", 0, 0), corner("A", 0, 1)]
    if tab > 0:
        outline = _with_tabs(outline, [edge(*pair[0]) for pair in seams], tab,
                             lambda p: any(0 < p[0] - m - x * s < s and 0 < p[1] - m - y * s < s
                                           for x, y in cells.values()))
    body = path(poly(outline), CUT, "outline")
    if tab > 0:
        for k, pair in enumerate(seams, 1):
            a, b = edge(*pair[0])
            body += path(poly([a, b], False), MOUNTAIN, f"tab{k}")
    folds = [(corner("C", 0, 0), corner("C", 1, 0)), (corner("C", 0, 0), corner("C", 0, 1)),
             (corner("C", 1, 0), corner("C", 1, 1)), (corner("D", 1, 0), corner("D", 1, 1)),
             (corner("C", 0, 1), corner("C", 1, 1))]
    for k, (a, b) in enumerate(folds):
        body += path(poly([a, b], False), MOUNTAIN, f"fold{k + 1}")
    for k, pair in enumerate(seams, 1):
        for c, side in pair:
            a, b = edge(c, side)
            body += edge_label(str(k), a, b, corner(c, 0.5, 0.5))
    return svg(4 * s + 2 * m, 3 * s + 2 * m, body)


def _with_tabs(outline, tab_edges, depth, inside):
    """The closed outline with a trapezoid tab (45 degree sides) outside each listed edge."""
    keys = {frozenset((tuple(a), tuple(b))) for a, b in tab_edges}
    out = []
    n = len(outline)
    for k in range(n):
        a, b = outline[k], outline[(k + 1) % n]
        out.append(a)
        if frozenset((tuple(a), tuple(b))) not in keys:
            continue
        dx, dy = b[0] - a[0], b[1] - a[1]
        ln = math.hypot(dx, dy)
        tx, ty = dx / ln, dy / ln
        nx, ny = -ty, tx
        mid = ((a[0] + b[0]) / 2 + nx * 1e-3, (a[1] + b[1]) / 2 + ny * 1e-3)
        if inside(mid):
            nx, ny = -nx, -ny
        out.append((a[0] + depth * (nx + tx), a[1] + depth * (ny + ty)))
        out.append((b[0] + depth * (nx - tx), b[1] + depth * (ny - ty)))
    return out


def pyramid(s=40.0, slant=45.0, m=10.0):
    """A square pyramid in two pieces: the base, and the four sides as a fan; 5 seams."""
    theta = 2 * math.asin(s / 2 / slant)  # apex angle of one side
    base = [(m, m + 20), (m + s, m + 20), (m + s, m + 20 + s), (m, m + 20 + s)]
    apex = (m + s + 20 + slant, m + 20 + s / 2 + 35)
    start = math.pi / 2 + 2 * theta  # the fan opens upwards
    fan = [(apex[0] + slant * math.cos(start - k * theta),
            apex[1] - slant * math.sin(start - k * theta)) for k in range(5)]
    body = path(poly(base), CUT, "base")
    body += path(poly([apex] + fan), CUT, "sides")
    for k in range(1, 4):
        body += path(poly([apex, fan[k]], False), MOUNTAIN, f"fold{k}")
    cx, cy = m + s / 2, m + 20 + s / 2
    # the base is seen from its back once folded: its labels run the other way round
    base_labels = [1, 4, 3, 2]
    for k in range(4):
        a, b = base[k], base[(k + 1) % 4]
        body += edge_label(str(base_labels[k]), a, b, (cx, cy))
        fa, fb = fan[k], fan[k + 1]
        mid = ((fa[0] + fb[0] + apex[0]) / 3, (fa[1] + fb[1] + apex[1]) / 3)
        body += edge_label(str(k + 1), fa, fb, mid)
    for a, b in ((apex, fan[0]), (apex, fan[4])):
        inside = ((fan[1][0] + fan[3][0] + 2 * apex[0]) / 4,
                  (fan[1][1] + fan[3][1] + 2 * apex[1]) / 4)
        body += edge_label("5", a, b, inside)
    xs = [p[0] for p in fan + [apex]]
    ys = [p[1] for p in fan + [apex] + base]
    return svg(max(xs) + m, max(ys) + m, body)


def band(r_top=30.0, r_bottom=50.0, height=40.0, m=10.0):
    """A lampshade: the development of a frustum (an annulus sector drawn with arcs);
    its two straight ends are glued (seam 1)."""
    slant = math.hypot(r_bottom - r_top, height)
    inner = r_top * slant / (r_bottom - r_top)
    outer = inner + slant
    phi = 2 * math.pi * r_bottom / outer
    a0, a1 = math.pi / 2 + phi / 2, math.pi / 2 - phi / 2  # symmetric about the up axis
    cx = m + outer
    cy = m + outer  # centre below the band (y down)

    def at(r, a):
        return (cx + r * math.cos(a), cy - r * math.sin(a))

    p0, p1, p2, p3 = at(outer, a0), at(outer, a1), at(inner, a1), at(inner, a0)
    big = 1 if phi > math.pi else 0
    d = (f"M{p0[0]:.15g},{p0[1]:.15g} A{outer:.15g},{outer:.15g} 0 {big} 1 {p1[0]:.15g},"
         f"{p1[1]:.15g} L{p2[0]:.15g},{p2[1]:.15g} A{inner:.15g},{inner:.15g} 0 {big} 0 "
         f"{p3[0]:.15g},{p3[1]:.15g} Z")
    body = path(d, CUT, "band")
    mid = at((inner + outer) / 2, math.pi / 2)
    body += edge_label("1", p0, p3, mid) + edge_label("1", p1, p2, mid)
    ys = [p0[1], p1[1], p2[1], p3[1], cy - outer]
    return svg(2 * outer + 2 * m, max(ys) + m, body)


def cone(radius=60.0, r_base=25.0, m=10.0):
    """A cone: a circle sector of the slant radius; its two radii are glued (seam 1)."""
    phi = 2 * math.pi * r_base / radius
    cx, cy = m + radius, m + radius
    a0, a1 = math.pi / 2 + phi / 2, math.pi / 2 - phi / 2

    def at(r, a):
        return (cx + r * math.cos(a), cy - r * math.sin(a))

    p0, p1 = at(radius, a0), at(radius, a1)
    big = 1 if phi > math.pi else 0
    d = (f"M{cx:.15g},{cy:.15g} L{p0[0]:.15g},{p0[1]:.15g} A{radius:.15g},{radius:.15g} 0 {big} 1 "
         f"{p1[0]:.15g},{p1[1]:.15g} Z")
    mid = at(radius / 2, math.pi / 2)
    body = path(d, CUT, "sector")
    body += edge_label("1", (cx, cy), p0, mid) + edge_label("1", (cx, cy), p1, mid)
    return svg(2 * radius + 2 * m, max(p0[1], cy) + m, body)


def waterbomb(s=200.0):
    """A waterbomb base in Origami Simulator's colours: valley diagonals, mountain
    midlines, all folded flat (opacity 1)."""
    body = f'<rect id="sheet" x="0" y="0" width="{s:g}" height="{s:g}" stroke="#000000" ' \
           'fill="none"/>\n'
    for k, (a, b) in enumerate((((0, 0), (s, s)), ((s, 0), (0, s)))):
        body += f'<path id="valley{k + 1}" d="{poly([a, b], False)}" stroke="#0000ff"/>\n'
    for k, (a, b) in enumerate((((0, s / 2), (s, s / 2)), ((s / 2, 0), (s / 2, s)))):
        body += f'<path id="mountain{k + 1}" d="{poly([a, b], False)}" stroke="#ff0000"/>\n'
    return svg(s, s, body, units="px")


def popup(w=200.0, h=140.0):
    """A box pop-up card (kirigami) in Origami Simulator's colours: the card's valley
    fold, two green cuts across it, and the box's mountain and valley folds at 90 degrees."""
    c = w / 2
    y1, y2, x1, x2 = 50.0, 90.0, 80.0, 120.0
    body = f'<rect id="card" x="0" y="0" width="{w:g}" height="{h:g}" stroke="#000000" ' \
           'fill="none"/>\n'
    lines = [("cut1", "#00ff00", [(x1, y1), (x2, y1)]), ("cut2", "#00ff00", [(x1, y2), (x2, y2)]),
             ("card1", "#0000ff", [(c, 0), (c, y1)]), ("card2", "#0000ff", [(c, y2), (c, h)]),
             ("box", "#ff0000", [(c, y1), (c, y2)]), ("side1", "#0000ff", [(x1, y1), (x1, y2)]),
             ("side2", "#0000ff", [(x2, y1), (x2, y2)])]
    for ident, colour, pts in lines:
        op = "" if colour == "#00ff00" else ' opacity="0.5"'
        body += f'<path id="{ident}" d="{poly(pts, False)}" stroke="{colour}"{op}/>\n'
    return svg(w, h, body, units="px")


NETS = {
    "cube_net.svg": cube_net,
    "cube_net_tabs.svg": lambda: cube_net(tab=8.0),
    "pyramid_two_pieces.svg": pyramid,
    "lampshade_band.svg": band,
    "cone.svg": cone,
    "waterbomb.svg": waterbomb,
    "popup_card.svg": popup,
}
#: nets read with their glue tabs cut off
TABS = {"cube_net_tabs.svg": "cut"}
#: mesh spacing for the picture and the README figures, in each drawing's units
SPACING = {"cube_net.svg": 4.0, "cube_net_tabs.svg": 4.0, "pyramid_two_pieces.svg": 4.0,
           "lampshade_band.svg": 4.0, "cone.svg": 4.0, "waterbomb.svg": 10.0, "popup_card.svg": 5.0}


#: the printed textures of the gallery scenes (the drawings as drawn, page box = uv)
TEXTURES = ["cube_net.svg", "cube_net_tabs.svg", "pyramid_two_pieces.svg",
            "lampshade_band.svg", "cone.svg", "waterbomb.svg", "popup_card.svg"]


def textures() -> None:
    """Write NAME.png beside each net in TEXTURES: its drawing rendered by
    ``render_drawing`` (1024 px on the long side), the texture its scene names."""
    from paperpbd.pattern.svg import layout_svg, render_drawing

    for name in TEXTURES:
        _, drawing = layout_svg(HERE / name, spacing=SPACING[name], tabs="keep")
        render_drawing(drawing, HERE / name.replace(".svg", ".png"), max_px=1024)


def picture(out: Path) -> None:
    import time

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from paperpbd.pattern.svg import layout_svg

    fig, axes = plt.subplots(2, 4, figsize=(20, 9.5))
    for ax in axes.ravel()[len(NETS):]:
        ax.axis("off")
    for ax, name in zip(axes.ravel(), NETS, strict=False):
        t = time.perf_counter()
        lay, drawing = layout_svg(HERE / name, spacing=SPACING[name], tabs=TABS.get(name, "keep"))
        dt = time.perf_counter() - t
        p = lay.pattern
        for ln in drawing.lines:  # the drawing as drawn (tabs that were cut off included)
            q = np.vstack([ln.points, ln.points[:1]]) if ln.closed else ln.points
            ax.plot(q[:, 0], q[:, 1], color="0.55", lw=0.6, ls=":")
        ax.triplot(p.rest[:, 0], p.rest[:, 1], p.triangles, lw=0.2, color="0.7")
        colours = {"M": "red", "V": "blue", "U": "purple", "F": "magenta"}
        for u, v in p.creases.edges:
            k = p.creases.assignment[np.flatnonzero((p.creases.edges[:, 0] == u)
                                                    & (p.creases.edges[:, 1] == v))[0]]
            ax.plot(*p.rest[[u, v]].T, color=colours[k], lw=1.0)
        for (u, v), li in zip(lay.boundary, lay.edge_line, strict=True):
            ax.plot(*p.rest[[u, v]].T, color="green" if li in lay.slit_lines else "black",
                    lw=0.8)
        for s in p.seams:
            for side in (s.a, s.b):
                ax.plot(*p.rest[side].T, color="orange", lw=2.5, alpha=0.6)
                mid = p.rest[side].mean(axis=0)
                ax.text(*mid, s.label, fontsize=8, ha="center", va="center")
        c = lay.crease_counts()
        ax.set_title(f"{name} ({drawing.convention}, {p.units}): {lay.pieces} piece(s), "
                     f"{c['mountain']}M {c['valley']}V, {len(lay.slit_lines)} cuts, "
                     f"{len(p.seams)} seams\n{p.n_vertices} vertices, {dt * 1000:.0f} ms",
                     fontsize=9)
        ax.set_aspect("equal")
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out, dpi=70)
    plt.close(fig)


if __name__ == "__main__":


    for name, make in NETS.items():
        (HERE / name).write_text(make())
    if "--textures" in sys.argv:
        textures()
    if "--picture" in sys.argv:
        picture(HERE / "gallery.png")

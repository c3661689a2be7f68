"""SVG patterns: crease patterns (Origami Simulator's colours) and printed nets.

Parsing is svgelements' (transforms applied, shapes turned into paths); curves are
flattened so that no chord is farther than ``tolerance`` from its curve.

Coordinates ("drawing coordinates", the ones ``info`` prints and a scene's ``near`` points
use): when the document's width and height are physical lengths (mm, cm, in, pt, pc, q)
they are millimetres on the page; otherwise they are the SVG's user units (the viewBox's
coordinates).  Nothing is rescaled to fit.  x is as in the file; y is flipped so that
the pattern is not mirrored (SVG's y points down): ``y = top + bottom - y_svg`` with the
page box (the viewBox, or 0..height) -- the page maps onto itself, and with a viewBox that
starts at 0, y is the height above the page's bottom edge.  ``svg_point`` undoes it.

Two conventions, chosen automatically (``convention="auto"``) and overridable:

* ``"origami"`` (Origami Simulator): the stroke colour says what a line is -- boundary
  black, mountain red, valley blue, cut green, undriven crease magenta (a free crease,
  assignment F), facet yellow (an ordinary mesh line); a fold's target angle is its
  opacity x stroke-opacity x 180 degrees (valley +, mountain -).  Chosen when the
  drawing has no dashed lines and uses these colours.
* ``"net"`` (printed nets, unfolding tools): solid lines are the outline and cuts,
  dashed lines are folds; the direction comes from ``mountain`` / ``valley``, each either
  a dash style (``"dash"``: equal dashes, ``"dash-dot"``: long and short dashes), a dash
  array (``"4 1 1 1"``) or a stroke colour (``"#ff0000"``).  A fold that matches neither
  (or both) is unassigned (U).
  Printed nets do not say how far to fold: M and V fold to ``fold_angle`` (default 180
  degrees: flat; 90 for a box), the glue seams decide the rest.  Numbers (SVG text)
  printed beside two outline edges become a seam between those edges.

Closed outlines enclose pieces, outlines inside pieces are holes (toggling paper /
background at each outline), open outlines or cut lines inside the paper are slits.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from paperpbd.errors import PatternError
from paperpbd.pattern.marks import Seam
from paperpbd.pattern.pattern import Pattern
from paperpbd.pattern.triangulate import Layout, Line, mesh_lines

#: Origami Simulator's colours (its import help) -> line kind
ORIGAMI_COLOURS = {"#000000": "outline", "#ff0000": "M", "#0000ff": "V", "#00ff00": "cut",
                   "#ff00ff": "F", "#ffff00": "facet"}
ROLE_NAMES = {"boundary": "outline", "outline": "outline", "mountain": "M", "valley": "V",
              "cut": "cut", "undriven": "F", "free": "F", "facet": "facet",
              "unassigned": "U"}
#: a stroke within this RGB distance (max over channels) of a convention colour is that colour
COLOUR_TOLERANCE = 40
#: physical units -> millimetres
MM_PER = {"mm": 1.0, "cm": 10.0, "in": 25.4, "pt": 25.4 / 72, "pc": 25.4 / 6, "q": 0.25}
PX_PER_MM = 96.0 / 25.4  # svgelements' (and CSS's) 96 px per inch
CONVENTIONS = ("auto", "origami", "net")
#: two edges a label pairs must agree in length within this fraction to become a seam
SEAM_LENGTH_TOLERANCE = 0.01
#: a label that names a glue seam: a short number or code ("12", "3a", "A7")
LABEL = re.compile(r"^[A-Za-z]?\d{1,4}[A-Za-z]?$")


@dataclass
class SvgDrawing:
    """What was read from an SVG, before meshing.

    Attributes:
        lines: drawn lines in drawing coordinates.
        labels: (text, (x, y)) glue labels found in the drawing.
        units: "mm" or "px" (user units).
        page: (x0, y0, x1, y1) the page box in drawing coordinates.
        flip: y_svg = flip - y (top + bottom of the page box in drawing units).
        convention: the convention used ("origami" or "net").
        problems: messages about elements that were skipped.
    """

    lines: list[Line]
    labels: list[tuple[str, tuple[float, float]]]
    units: str
    page: tuple[float, float, float, float]
    flip: float
    convention: str
    problems: list[str] = field(default_factory=list)

    def svg_point(self, x: float, y: float) -> tuple[float, float]:
        """The drawing point (x, y) in the SVG's own (y down) coordinates of the same units."""
        return x, self.flip - y


def _hex(colour) -> str | None:
    if colour is None or getattr(colour, "value", None) is None:
        return None
    return f"#{colour.red:02x}{colour.green:02x}{colour.blue:02x}"


def _rgb(text: str) -> tuple[int, int, int]:
    import svgelements as se

    c = se.Color(text)
    if c.value is None:
        raise PatternError(f"not a colour: {text!r}")
    return c.red, c.green, c.blue


def _near(hex_a: str, hex_b: str) -> bool:
    a, b = _rgb(hex_a), _rgb(hex_b)
    return max(abs(x - y) for x, y in zip(a, b, strict=True)) <= COLOUR_TOLERANCE


def _length(text: str | None, what: str, path: Path) -> tuple[float, str] | None:
    if text is None:
        return None
    m = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z%]*)\s*", text)
    if not m:
        raise PatternError(f"{path}: cannot read the document {what} {text!r}")
    unit = m.group(2).lower()
    if unit not in ("", "px", "%") and unit not in MM_PER:
        raise PatternError(f"{path}: unknown units '{m.group(2)}' in the document {what} "
                           f"{text!r} (known: px, mm, cm, in, pt, pc, q, or none)")
    if not float(m.group(1)) > 0:
        raise PatternError(f"{path}: the document {what} {text!r} must be above 0")
    return float(m.group(1)), unit


def _user_unit_source(path: Path, root):
    """The SVG as svgelements should read it: with a viewBox, the root's width and height
    are replaced by the viewBox's size, so that svgelements' coordinates are the user
    units themselves (no px-per-unit factor, exact for exact input); the page's size is
    read from the original attributes."""
    import io

    vb = root.get("viewBox")
    text = path.read_text(errors="replace")
    if not vb:
        return io.StringIO(text)
    try:
        _, _, w, h = (float(v) for v in re.split(r"[\s,]+", vb.strip()))
    except ValueError:
        return io.StringIO(text)
    m = re.search(r"<svg\b[^>]*>", text)
    if not m:
        return io.StringIO(text)
    tag = m.group(0)
    for name, value in (("width", w), ("height", h)):
        new = f'{name}="{value!r}"'
        tag, k = re.subn(rf'(?<=\s){name}\s*=\s*("[^"]*"|\'[^\']*\')', new, tag, count=1)
        if not k:
            tag = tag[:4] + f" {new}" + tag[4:]
    return io.StringIO(text[:m.start()] + tag + text[m.end():])


def _dash_numbers(text) -> tuple[float, ...] | None:
    try:
        nums = [float(x) for x in re.split(r"[\s,]+", str(text).strip()) if x]
    except ValueError:
        return None
    if not nums or sum(nums) <= 0 or min(nums) < 0:
        return None
    return tuple(nums * 2 if len(nums) % 2 else nums)  # an odd list repeats (SVG rule)


def _dash_style(values: dict) -> tuple[str, tuple[float, ...]] | None:
    """None for a solid stroke, else ("dash" (equal dashes) or "dash-dot" (long and short
    dashes), the dash array)."""
    raw = values.get("stroke-dasharray")
    if raw is None or str(raw).strip().lower() in ("none", "", "0"):
        return None
    nums = _dash_numbers(raw)
    if nums is None:
        return ("dash", ())
    on = nums[0::2]
    return ("dash-dot" if min(on) < 0.5 * max(on) else "dash"), nums


def _flatten(path, tol: float) -> list[tuple[np.ndarray, bool]]:
    """svgelements Path -> list of (points (K, 2), closed) in svgelements' px coordinates."""
    import svgelements as se

    out = []
    for sub in path.as_subpaths():
        pts, closed = [], False
        for seg in se.Path(sub):
            if isinstance(seg, se.Move):
                if pts:
                    out.append((np.array(pts), closed))
                pts, closed = [(seg.end.x, seg.end.y)], False
            elif isinstance(seg, se.Close):
                closed = True
            elif isinstance(seg, se.Line):
                pts.append((seg.end.x, seg.end.y))
            else:  # a curve: subdivide until every chord is within tol
                if not pts:
                    pts.append((seg.start.x, seg.start.y))
                pts += _curve_points(seg, tol)
        if len(pts) >= 2:
            out.append((np.array(pts, np.float64), closed))
    return out


def _curve_points(seg, tol: float, depth: int = 14) -> list[tuple[float, float]]:
    def pt(t):
        p = seg.point(t)
        return np.array([p.x, p.y], np.float64)

    out = []

    def rec(t0, p0, t1, p1, d):
        tm = 0.5 * (t0 + t1)
        pm = pt(tm)
        # the chord's distance to the curve at the middle and quarter points
        q1, q3 = pt(0.5 * (t0 + tm)), pt(0.5 * (tm + t1))
        chord = p1 - p0
        ln = np.linalg.norm(chord)

        def dist(q):
            if ln == 0:
                return float(np.linalg.norm(q - p0))
            return abs(chord[0] * (q[1] - p0[1]) - chord[1] * (q[0] - p0[0])) / ln

        if d >= depth or max(dist(pm), dist(q1), dist(q3)) <= tol:
            out.append((float(p1[0]), float(p1[1])))
            return
        rec(t0, p0, tm, pm, d + 1)
        rec(tm, pm, t1, p1, d + 1)

    rec(0.0, pt(0.0), 1.0, pt(1.0), 0)
    return out


def _check_elements(root, path) -> None:
    """Every transform and path data readable, named by element: svgelements reads the
    whole document at once, and its errors name none ("list index out of range" for
    rotate(abc)); path data it cannot read it drops, and the drawing then had "no
    stroked lines"."""
    import svgelements as se

    counter: dict[str, int] = {}
    for el in root.iter():
        tag = el.tag.rsplit("}", 1)[-1]
        counter[tag] = counter.get(tag, 0) + 1
        name = f"<{tag} id=\"{el.get('id')}\">" if el.get("id") else f"<{tag}> #{counter[tag]}"
        t = el.get("transform")
        if t is not None:
            try:
                m = se.Matrix(t)
                ok = all(math.isfinite(v) for v in (m.a, m.b, m.c, m.d, m.e, m.f))
            except Exception:  # noqa: BLE001 - svgelements raises several kinds
                ok = False
            if not ok:
                raise PatternError(f"{path}: {name}: unreadable transform {t!r}")
        d = el.get("d") if tag == "path" else None
        if d is not None:
            try:
                se.Path(d)
            except Exception:  # noqa: BLE001
                raise PatternError(f"{path}: {name}: unreadable path data {d!r}") from None


def _check_viewbox(text: str | None, path) -> None:
    """A viewBox is four finite numbers, its width and height above 0 (svgelements
    divides by them)."""
    if text is None:
        return
    parts = text.replace(",", " ").split()
    try:
        values = [float(v) for v in parts]
    except ValueError:
        values = []
    if len(values) != 4 or not all(math.isfinite(v) for v in values) \
            or not (values[2] > 0 and values[3] > 0):
        raise PatternError(f"{path}: the <svg> viewBox {text!r} is not four numbers "
                           "x y width height with width and height above 0")


def read_svg(path: str | Path, convention: str = "auto", colours: dict | None = None,
             mountain: str = "dash-dot", valley: str = "dash",
             tolerance: float | None = None, fold_angle: float = 180.0) -> SvgDrawing:
    """Read the lines and glue labels of an SVG (see the module docstring).

    Args:
        convention: "auto", "origami" or "net".
        colours: origami convention: role -> colour overrides, e.g. {"mountain": "#e00000"};
            a role's colour None leaves that role's lines out (e.g. {"undriven": None})
            (roles: boundary, mountain, valley, cut, undriven, facet, unassigned).
        mountain, valley: net convention: how each fold direction is drawn ("dash",
            "dash-dot", a dash array such as "4 1 1 1", or a colour).
        tolerance: curve flattening tolerance in drawing units (default 1e-3 of the page's
            diagonal).
        fold_angle: net convention: how far the folds fold, degrees (0..180; mountains
            to -fold_angle, valleys to +fold_angle), since a printed net does not say.
    """
    import svgelements as se

    path = Path(path)
    if not path.exists():
        raise PatternError(f"{path}: no such file")
    try:
        fold_angle = float(fold_angle)
    except (TypeError, ValueError):
        fold_angle = math.nan
    if not 0 <= fold_angle <= 180:
        raise PatternError(f"{path}: fold_angle must be a number of degrees in 0..180")
    for what, spec in (("mountain", mountain), ("valley", valley)):
        _check_style(what, spec, path)
    if tolerance is not None and not (isinstance(tolerance, (int, float))
                                      and math.isfinite(tolerance) and tolerance > 0):
        raise PatternError(f"{path}: tolerance must be a distance > 0, got {tolerance!r}")
    if convention not in CONVENTIONS:
        raise PatternError(f"{path}: unknown SVG convention {convention!r} "
                           f"(valid: {', '.join(CONVENTIONS)})")
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError, UnicodeDecodeError) as exc:
        raise PatternError(f"{path}: unreadable SVG ({exc})") from None
    if not root.tag.endswith("svg"):
        raise PatternError(f"{path}: unreadable SVG (the root element is <{root.tag}>, "
                           "not <svg>)")
    width = _length(root.get("width"), "width", path)
    height = _length(root.get("height"), "height", path)
    _check_viewbox(root.get("viewBox"), path)
    _check_elements(root, path)
    physical = [w for w in (width, height) if w is not None and w[1] in MM_PER]
    try:
        svg = se.SVG.parse(_user_unit_source(path, root), reify=True)
    except Exception as exc:  # noqa: BLE001 - svgelements raises many kinds on bad input
        raise PatternError(f"{path}: unreadable SVG ({exc})") from None
    # svgelements maps the viewBox onto the viewport in px; undo that exactly to get user
    # units, then (physical documents) scale user units to mm ourselves, so that no
    # rounded px-per-mm constant enters the coordinates
    vt = svg.viewbox_transform if svg.viewbox is not None else None
    to_user = ~se.Matrix(vt) if vt else se.Matrix()
    vb = svg.viewbox
    if physical:
        units = "mm"
        mm = [w[0] * MM_PER[w[1]] if w is not None and w[1] in MM_PER else None
              for w in (width, height)]
        mm = [m if m is not None else next(x for x in mm if x is not None) for m in mm]
        if vb is not None:
            sx, sy = mm[0] / vb.width, mm[1] / vb.height
            to_draw = to_user * se.Matrix(f"translate({-vb.x},{-vb.y})") * \
                se.Matrix(f"scale({sx},{sy})")
        else:
            to_draw = to_user * se.Matrix(f"scale({1 / PX_PER_MM})")
        page = (0.0, 0.0, mm[0], mm[1])
    else:
        units = "px"
        to_draw = to_user
        if vb is not None:
            page = (vb.x, vb.y, vb.x + vb.width, vb.y + vb.height)
        else:
            page = (0.0, 0.0, float(svg.width or 0), float(svg.height or 0))
    flip = page[1] + page[3]
    scale = math.sqrt(abs(to_draw.determinant))

    raw = []  # (points in drawing coords, closed, stroke hex, dash, opacity, name)
    labels = []
    problems = []
    counter: dict[str, int] = {}
    diag = math.hypot(page[2] - page[0], page[3] - page[1])
    for el in svg.elements():
        tag = el.values.get("tag", type(el).__name__.lower()) if hasattr(el, "values") else ""
        if isinstance(el, se.Text):
            text = (el.text or "").strip()
            if LABEL.match(text):
                x, y = float(el.x or 0), float(el.y or 0)
                fs = float(el.font_size or 0)
                anchor = getattr(el, "anchor", "start") or "start"
                shift = {"start": 0.3, "middle": 0.0, "end": -0.3}.get(anchor, 0.0)
                # the label's middle, not its baseline start: half a glyph per character
                px, py = x + shift * fs * len(text), y - 0.35 * fs
                p = se.Point(px, py) * el.transform * to_draw
                labels.append((text, (float(p.x), flip - float(p.y))))
            continue
        if not isinstance(el, se.Shape):
            continue
        counter[tag] = counter.get(tag, 0) + 1
        name = f"<{tag} id=\"{el.id}\">" if el.id else f"<{tag}> #{counter[tag]}"
        stroke = _hex(el.stroke)
        if stroke is None:
            continue  # unstroked (filled) shapes are not lines
        if str(el.values.get("visibility", "visible")).strip() in ("hidden", "collapse"):
            continue
        op = 1.0
        for key in ("opacity", "stroke-opacity"):  # SVG: unreadable -> 1, clamped to 0..1
            text = el.values.get(key)
            if text is None or str(text).strip() == "":
                continue
            try:
                value = float(text)
            except ValueError:
                value = math.nan
            if not 0 <= value <= 1:
                taken = 1.0 if not math.isfinite(value) else min(max(value, 0.0), 1.0)
                problems.append(f"{name}: {key} {text!r} is not a number in 0..1 (taken as "
                                f"{taken:g}, as SVG readers do); it sets the fold angle")
                value = taken
            op *= value
        dash = _dash_style(el.values)
        tol_px = (tolerance if tolerance is not None else 1e-3 * (diag or 1.0)) / (scale or 1.0)
        shape = se.Path(el)
        shape.reify()  # a rotated rect or ellipse keeps its transform until reified
        subs = _flatten(shape, tol_px)
        for k, (pts, closed) in enumerate(subs):
            q = np.array([tuple(se.Point(x, y) * to_draw) for x, y in pts], np.float64)
            q[:, 1] = flip - q[:, 1]
            if closed and len(q) > 2 and np.allclose(q[0], q[-1]):
                q = q[:-1]
            elif not closed and len(q) > 3 and np.array_equal(q[0], q[-1]):
                q, closed = q[:-1], True
            sub_name = name if len(subs) == 1 else f"{name} subpath {k + 1}"
            raw.append((q, closed, stroke, dash, op, sub_name))
    if not raw:
        raise PatternError(f"{path}: the SVG has no stroked lines")
    if convention == "auto":
        dashed = any(r[3] is not None for r in raw)
        palette = set(ORIGAMI_COLOURS) - {"#000000"}
        coloured = any(any(_near(r[2], c) for c in palette) for r in raw)
        convention = "net" if dashed or labels or not coloured else "origami"
    lines = []
    if convention == "origami":
        table = dict(ORIGAMI_COLOURS)
        left_out = {}  # colour -> role: lines the caller leaves out (a role's colour null)
        for role, colour in (colours or {}).items():
            if role not in ROLE_NAMES:
                raise PatternError(f"{path}: unknown line role {role!r} in colours "
                                   f"(valid: {', '.join(sorted(ROLE_NAMES))})")
            kind = ROLE_NAMES[role]
            if colour is None:
                left_out.update({c: role for c, k in table.items() if k == kind})
                table = {c: k for c, k in table.items() if k != kind}
                continue
            table = {c: k for c, k in table.items() if k != kind}
            try:
                table[_hex(_colour(colour))] = kind
            except PatternError:
                raise PatternError(f"{path}: colours.{role}: {colour!r} is not a colour") \
                    from None
        for q, closed, stroke, _dash, op, name in raw:
            kind = table.get(stroke) or next(
                (k for c, k in table.items() if _near(stroke, c)), None)
            if kind is None and (stroke in left_out
                                 or any(_near(stroke, c) for c in left_out)):
                continue  # colours.<role>: null
            if kind is None:
                problems.append(f"{name}: stroke colour {stroke} is none of the crease "
                                "pattern colours (ignored)")
                continue
            angle = float("nan")
            if kind in ("M", "V"):
                angle = (-1.0 if kind == "M" else 1.0) * 180.0 * min(max(op, 0.0), 1.0)
            lines.append(Line(q, kind, closed, angle, name))
    else:
        for q, closed, stroke, dash, _op, name in raw:
            if dash is None:
                lines.append(Line(q, "outline", closed, name=name))
                continue
            is_m = _matches(mountain, dash, stroke, path)
            is_v = _matches(valley, dash, stroke, path)
            kind = "M" if is_m and not is_v else "V" if is_v and not is_m else "U"
            lines.append(Line(q, kind, closed, -fold_angle if kind == "M" else fold_angle,
                              name=name))
    return SvgDrawing(lines, labels, units, page, flip, convention, problems)


def _check_style(what: str, spec, path) -> None:
    """A fold style is "dash", "dash-dot", a dash array or a colour (``_matches``); said
    at once, not only when a dashed line is met (a drawing of solid lines then failed
    on its outlines)."""
    if isinstance(spec, str) and (spec in ("dash", "dash-dot")
                                  or re.fullmatch(r"[\d.\s,]+", spec)):
        return
    try:
        ok = isinstance(spec, str) and _hex(_colour(spec)) is not None
    except Exception:  # noqa: BLE001 - svgelements' colour parser raises several kinds
        ok = False
    if not ok:
        raise PatternError(f"{path}: {what} style {spec!r} is neither 'dash', 'dash-dot', "
                           "a dash array nor a colour")


def _matches(spec: str, dash: tuple, stroke: str, path: Path) -> bool:
    """Whether a dashed line (dash = (style, dash array)) of this stroke colour is drawn
    as ``spec``: "dash", "dash-dot", a dash array ("4 1 1 1", equal within 1%) or a colour."""
    if spec in ("dash", "dash-dot"):
        return dash[0] == spec
    nums = _dash_numbers(spec) if re.fullmatch(r"[\d.\s,]+", spec) else None
    if nums is not None:
        have = dash[1]
        return len(have) == len(nums) and all(
            abs(a - b) <= 0.01 * max(nums) for a, b in zip(have, nums, strict=True))
    try:
        return _near(stroke, _hex(_colour(spec)) or spec)
    except PatternError:
        raise PatternError(f"{path}: fold style {spec!r} is neither 'dash', 'dash-dot', "
                           "a dash array nor a colour") from None


def _colour(spec: str):
    import svgelements as se

    c = se.Color(spec)
    # svgelements reads an unknown colour name as black: tell real black from it
    black = re.fullmatch(r"\s*(black|#0{3}|#0{6}|rgb\(\s*0+\s*,\s*0+\s*,\s*0+\s*\))\s*",
                         str(spec), re.IGNORECASE)
    if c.value is None or (c.value == 0xFF and not black):
        raise PatternError(spec)
    return c


def layout_svg(path: str | Path, spacing: float | None = None, convention: str = "auto",
               colours: dict | None = None, mountain: str = "dash-dot", valley: str = "dash",
               tolerance: float | None = None, min_angle: float = 20.0,
               snap: float | None = None, strict: bool = True,
               tabs: str = "keep", fold_angle: float = 180.0,
               flat_faces: bool = False) -> tuple[Layout, SvgDrawing]:
    """Read and mesh an SVG; the Layout's pattern carries creases, seams and units.

    ``tabs="cut"`` cuts off glue tabs (shallow flaps hinged on one straight fold, see
    triangulate._tabs): the fold becomes outline, and a glue number printed beside it
    pairs that edge, which the seam then zips where the tab would have been glued.
    ``flat_faces`` holds the faces between the lines flat, as card (see mesh_lines)."""
    import dataclasses

    if tabs not in ("keep", "cut"):
        raise PatternError(f"{path}: tabs must be 'keep' or 'cut', got {tabs!r}")
    if not isinstance(flat_faces, bool):
        raise PatternError(f"{path}: flat_faces must be true or false, got {flat_faces!r}")
    drawing = read_svg(path, convention, colours, mountain, valley, tolerance, fold_angle)
    layout = mesh_lines(drawing.lines, spacing, min_angle, snap, str(path), drawing.units,
                        drawing.page, strict, cut_tabs=tabs == "cut",
                        flat_faces=flat_faces)
    layout.problems[:0] = drawing.problems
    seams, seam_problems = _seams(layout, drawing)
    layout.problems += seam_problems
    layout.pattern = dataclasses.replace(layout.pattern, seams=tuple(seams),
                                         notes=tuple(layout.problems))
    return layout, drawing


def load_svg(path: str | Path, **options) -> Pattern:
    """An SVG as a Pattern (options as ``layout_svg``)."""
    return layout_svg(path, **options)[0].pattern


def _seams(layout: Layout, drawing: SvgDrawing) -> tuple[list[Seam], list[str]]:
    """Pair the outline segments nearest to two equal labels."""
    problems: list[str] = []
    if not drawing.labels:
        return [], problems
    # candidates: drawn segments with boundary edges in the mesh (outline, or the fold of
    # a glue tab that was cut off)
    on = layout.edge_line >= 0
    cand = sorted(set(zip(layout.edge_line[on].tolist(), layout.edge_segment[on].tolist(),
                          strict=True)))
    if not cand:
        return [], problems
    segs = np.array([layout.lines[li].segments()[si] for li, si in cand])  # (C, 2, 2)
    groups: dict[str, list[tuple[float, float]]] = {}
    for text, xy in drawing.labels:
        groups.setdefault(text, []).append(xy)
    seams = []
    for text, points in groups.items():
        if len(points) != 2:
            problems.append(f"glue label {text!r} appears {len(points)} time(s), not twice "
                            "(no seam made)")
            continue
        picks = [_nearest_segment(segs, np.array(p)) for p in points]
        if picks[0] == picks[1]:
            problems.append(f"glue label {text!r}: both labels are nearest the same edge")
            continue
        a = layout.boundary_path(*cand[picks[0]])
        b = layout.boundary_path(*cand[picks[1]])[::-1]
        rest = layout.pattern.rest
        la = np.linalg.norm(np.diff(rest[a], axis=0), axis=1).sum()
        lb = np.linalg.norm(np.diff(rest[b], axis=0), axis=1).sum()
        if abs(la - lb) > SEAM_LENGTH_TOLERANCE * max(la, lb):
            # glue would have to stretch the paper: a labelling slip, not a seam
            problems.append(f"glue label {text!r}: the two edges differ in length "
                            f"({la:.4g} and {lb:.4g} {drawing.units}; no seam made)")
            continue
        seams.append(Seam(a, b, text))
    return seams, problems


def _nearest_segment(segs: np.ndarray, p: np.ndarray) -> int:
    a, b = segs[:, 0], segs[:, 1]
    d = b - a
    ln2 = np.maximum((d ** 2).sum(1), 1e-300)
    t = np.clip(((p - a) * d).sum(1) / ln2, 0, 1)
    dist = np.linalg.norm(a + t[:, None] * d - p, axis=1)
    return int(np.argmin(dist))


#: how render_drawing draws each kind of line: (RGB, width in px, dash pattern in px)
DRAW_STYLES = {"outline": ((0, 0, 0), 3, ()), "cut": ((0, 150, 0), 3, ()),
               "M": ((210, 0, 0), 3, (18, 6, 4, 6)), "V": ((0, 0, 210), 3, (12, 8)),
               "U": ((130, 0, 160), 3, (12, 8)), "F": ((220, 0, 220), 2, (6, 6)),
               "facet": ((200, 200, 120), 1, ())}


def render_drawing(drawing: SvgDrawing, path: str | Path, px_per_unit: float | None = None,
                   max_px: int = 2048) -> Path:
    """Draw the parsed lines (and glue labels) of a drawing as a PNG of its page box, the
    printed texture of a pattern read from it (the pattern's uv map the page onto the
    image).  Folds are drawn dashed (mountain dash-dot), coloured by kind."""
    from PIL import Image, ImageDraw

    from paperpbd.core.files import atomic_write

    x0, y0, x1, y1 = drawing.page
    if not (x1 > x0 and y1 > y0):
        pts = np.concatenate([ln.points for ln in drawing.lines])
        (x0, y0), (x1, y1) = pts.min(0), pts.max(0)
    ppu = px_per_unit or max_px / max(x1 - x0, y1 - y0)
    w, h = max(int(round((x1 - x0) * ppu)), 1), max(int(round((y1 - y0) * ppu)), 1)
    im = Image.new("RGB", (w, h), (255, 255, 255))
    draw = ImageDraw.Draw(im)

    def px(p):
        return [((x - x0) * ppu, (y1 - y) * ppu) for x, y in p]

    for kind in reversed(list(DRAW_STYLES)):  # outlines last, on top
        colour, width, dash = DRAW_STYLES[kind]
        for ln in drawing.lines:
            if ln.kind != kind:
                continue
            p = np.array(px(np.vstack([ln.points, ln.points[:1]]) if ln.closed else ln.points))
            for a, b in _dashes(p, dash):
                draw.line([tuple(a), tuple(b)], fill=colour, width=width)
    size = max(12, int(0.012 * max(w, h)))
    try:
        from PIL import ImageFont

        font = ImageFont.load_default(size)
    except (TypeError, OSError):  # older Pillow: a fixed bitmap font
        font = None
    for text, (x, y) in drawing.labels:
        (u, v), = px([(x, y)])
        draw.text((u, v), text, fill=(0, 0, 0), font=font, anchor="mm")
    path = Path(path)
    return atomic_write(path, lambda tmp: im.save(tmp, format="PNG"))


def _dashes(p: np.ndarray, dash: tuple) -> list[tuple[np.ndarray, np.ndarray]]:
    """Pieces (a, b) of the polyline p (K, 2) that are inked with the dash pattern."""
    segs = list(zip(p[:-1], p[1:], strict=True))
    if not dash:
        return segs
    out = []
    period = float(sum(dash))
    bounds = np.cumsum((0.0,) + tuple(dash))  # on/off intervals within one period
    s0 = 0.0
    for a, b in segs:
        ln = float(np.linalg.norm(b - a))
        if ln == 0:
            continue
        k = np.floor(s0 / period)
        while k * period < s0 + ln:
            for i in range(0, len(dash), 2):
                lo, hi = k * period + bounds[i], k * period + bounds[i + 1]
                lo, hi = max(lo, s0), min(hi, s0 + ln)
                if hi > lo:
                    out.append((a + (lo - s0) / ln * (b - a), a + (hi - s0) / ln * (b - a)))
            k += 1
        s0 += ln
    return out

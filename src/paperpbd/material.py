"""Paper as a material: bending stiffness relative to stretching from thickness and
modulus, and the numbers the simulator takes.

A sheet of thickness t and Young's modulus E (Poisson ratio nu) has

    stretching stiffness   S = E t                      [N/m]
    bending rigidity       D = E t^3 / (12 (1 - nu^2))  [N m]   (Kirchhoff plate)

and their ratio is a length squared, the bending length l_b^2 = D / S =
t^2 / (12 (1 - nu^2)): 30 micrometres for copy paper.  How much a sheet of size L
resists bending against stretching is (l_b / L)^2, about 1e-7 for an A4 sheet of
copy paper: paper is, to the simulator's precision, inextensible.

The simulator's weights are relative to its stretch links: a mesh edge of rest
length L carries 0.5 * 1 * dL^2 (dL in scene units).  Physically an edge stands
for the membrane over its share a_e of the area (a_e = sheet area / edges), so
its weight is S a_e / L^2 [N/m], and one scene unit is ``length_unit`` metres.
Dividing a physical weight by S a_e / L^2 * length_unit^2 gives the simulator's
weight.  Two bending energies, two mappings:

- ``isometric_stiffness``: the isometric kind (constraints/isometric.py, Bergou et
  al. 2006) has energy 0.5 w |c|^2 per interior edge with c dimensionless; its sum
  at w = 1 is BERGOU_NORMALISATION (3) times 0.5 * integral (k1 + k2)^2 dA on
  regular meshes (tests/test_isometric.py; 10% more on jittered Delaunay meshes),
  so the plate's 0.5 D integral (k1 + k2)^2 dA is w = D / 3 physically, and

      w_iso = (D / 3) * L^2 / (S a_e length_unit^2) = (l_b / length_unit)^2 L^2 / (3 a_e)

  (L^2 / a_e = 2 sqrt(3) on an equilateral mesh).  A quadratic energy: one number
  is right at every curvature.
- ``bend_stiffness``: the paper's compression-only bend links (the Simulator's
  ``bend_stiffness`` k today) are quartic in the curvature: a link of rest length
  l across a hinge bent at curvature kappa (hinge along the ruling) shortens by
  l - (2 / kappa) sin(kappa l / 2) ~ kappa^2 l^3 / 24, energy 0.5 k S_e dl^2 with
  S_e the stretch weight above.  No single k matches the plate at every
  curvature; ``bend_stiffness`` gives the k that matches it at bend radius R
  (0.5 D kappa^2 a_h per hinge, a_h = area / interior edges):

      k = 576 (a_h / a_e) l_b^2 L^2 R^2 / l^6      (all lengths in the same unit)

  = 21.3 (l_b R)^2 / L^4 on an equilateral mesh (l = sqrt(3) L).  k grows as R^2:
  at the radius of the bend it is asked about, the links weigh what the paper
  does, gentler bends are too soft, sharper ones too stiff.

Presets (``PRESETS``): typical values, not measurements of one product.
Thickness from the grammage at ~0.8-0.86 g/cm^3 (office paper 80 g/m^2 is sold
as ~0.10 mm); E of machine-made printing paper is 2-8 GPa, higher along the
machine direction (K. Niskanen (ed.), Paper Physics, 2nd ed., Paperi ja Puu 2008,
ch. 5; M. Alava and K. Niskanen, Rep. Prog. Phys. 69 (2006) 669), taken here as
the geometric middle; in-plane Poisson ratio ~0.2-0.4 (G. A. Baum, D. C. Brennan,
C. C. Habeger, Tappi 64 (1981) 97), taken as 0.3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from paperpbd.errors import PaperpbdError

#: Bergou's energy at unit weight over 0.5 * integral (k1 + k2)^2 dA for isometric
#: bending on regular meshes (equilateral: 3.00 within 0.1% at 160 x 40 rows;
#: tests/test_isometric.py measures it)
BERGOU_NORMALISATION = 3.0
#: the equilateral mesh's L^2 / a_e: edge length squared over area per edge
EQUILATERAL_EDGE_AREA = 2.0 * math.sqrt(3.0)


@dataclass(frozen=True)
class Material:
    """A paper or card.

    Attributes:
        name: the preset's name.
        grammage: g/m^2 (what the packet says).
        thickness: t in metres.
        youngs_modulus: E in pascals (in-plane, the mean of the two directions).
        poisson_ratio: nu (in-plane).
    """

    name: str
    grammage: float
    thickness: float
    youngs_modulus: float
    poisson_ratio: float = 0.3

    def __post_init__(self):
        for field in ("grammage", "thickness", "youngs_modulus"):
            v = getattr(self, field)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise PaperpbdError(f"material '{self.name}': {field} must be a positive "
                                    f"number, got {v!r}")
        if not 0.0 <= self.poisson_ratio < 0.5:
            raise PaperpbdError(f"material '{self.name}': poisson_ratio must be in [0, 0.5), "
                                f"got {self.poisson_ratio!r}")

    @property
    def stretching_stiffness(self) -> float:
        """S = E t in N/m."""
        return self.youngs_modulus * self.thickness

    @property
    def bending_rigidity(self) -> float:
        """D = E t^3 / (12 (1 - nu^2)) in N m."""
        return (self.youngs_modulus * self.thickness ** 3
                / (12.0 * (1.0 - self.poisson_ratio ** 2)))

    @property
    def bending_length(self) -> float:
        """l_b = sqrt(D / S) = t / sqrt(12 (1 - nu^2)) in metres."""
        return math.sqrt(self.bending_rigidity / self.stretching_stiffness)

    def isometric_stiffness(self, length_unit: float, sheet=None) -> float:
        """The weight of ``constraints.isometric.isometric_bending`` in the simulator's
        units (module docstring): (l_b / length_unit)^2 L^2 / (3 a_e), with L^2 the
        mean squared rest edge length and a_e the area per edge of ``sheet`` (a
        SheetModel; an equilateral mesh's 2 sqrt(3) when None).  ``length_unit``:
        metres per scene unit (1e-3 for a pattern drawn in millimetres)."""
        _check_unit(length_unit)
        ratio = EQUILATERAL_EDGE_AREA if sheet is None else _edge_area_ratio(sheet)
        return (self.bending_length / length_unit) ** 2 * ratio / BERGOU_NORMALISATION

    def bend_stiffness(self, length_unit: float, bend_radius: float, sheet=None) -> float:
        """The Simulator's ``bend_stiffness`` k (its bend links' weight) whose energy
        equals the plate's at bend radius ``bend_radius`` (scene units): 576 (a_h /
        a_e) l_b^2 L^2 R^2 / l^6 with L^2 the mean squared rest edge length, l the mean
        rest bend-link length and a_h / a_e the edges per interior edge of ``sheet``
        (an equilateral mesh of edge L when None: then ``bend_radius`` is in edge
        lengths, L = 1, and a_h = a_e)."""
        _check_unit(length_unit)
        if not (math.isfinite(bend_radius) and bend_radius > 0):
            raise PaperpbdError(f"bend_radius must be a positive number, got {bend_radius!r}")
        if sheet is None:
            edge2, link, share = 1.0, math.sqrt(3.0), 1.0
        else:
            edge2 = float(np.mean(np.asarray(sheet.edge_rest_length) ** 2))
            link = float(np.mean(sheet.bend_rest_length))
            # a hinge's share of the area over an edge's: edges / interior edges
            share = len(sheet.edge_rest_length) / max(1, len(sheet.bend_rest_length))
        lb = self.bending_length / length_unit
        return 576.0 * share * lb ** 2 * edge2 * bend_radius ** 2 / link ** 6

    def mapping(self, length_unit: float, bend_radius: float, sheet=None) -> dict:
        """Every derived number, with units, for a note or a scene's metrics."""
        return {"material": self.name, "grammage_g_m2": self.grammage,
                "thickness_m": self.thickness, "youngs_modulus_pa": self.youngs_modulus,
                "poisson_ratio": self.poisson_ratio,
                "stretching_stiffness_n_m": self.stretching_stiffness,
                "bending_rigidity_n_m": self.bending_rigidity,
                "bending_length_m": self.bending_length, "length_unit_m": length_unit,
                "isometric_stiffness": self.isometric_stiffness(length_unit, sheet),
                "bend_stiffness": self.bend_stiffness(length_unit, bend_radius, sheet),
                "bend_stiffness_radius": bend_radius}


def _check_unit(length_unit: float) -> None:
    if not (isinstance(length_unit, (int, float)) and math.isfinite(length_unit)
            and length_unit > 0):
        raise PaperpbdError(f"length_unit (metres per scene unit) must be a positive "
                            f"number, got {length_unit!r}")


def _edge_area_ratio(sheet) -> float:
    """Mean squared rest edge length over area per edge, L^2 / a_e, of a sheet."""
    edge2 = float(np.mean(np.asarray(sheet.edge_rest_length) ** 2))
    return edge2 * len(sheet.edge_rest_length) / sheet.pattern.area()


#: name -> Material: common paper weights (typical values; module docstring)
PRESETS: dict[str, Material] = {m.name: m for m in (
    Material("paper-80", grammage=80.0, thickness=0.10e-3, youngs_modulus=4.0e9),
    Material("paper-160", grammage=160.0, thickness=0.19e-3, youngs_modulus=4.0e9),
    Material("card-300", grammage=300.0, thickness=0.35e-3, youngs_modulus=3.5e9),
)}


def preset(name: str) -> Material:
    """The preset called ``name``; a PaperpbdError listing the presets otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise PaperpbdError(f"unknown material '{name}'; presets: "
                            f"{', '.join(PRESETS)}") from None

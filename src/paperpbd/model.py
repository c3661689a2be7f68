"""Model: what the solvers read, built once and never changed.

The sheet's topology and rest state (``SheetModel``), the material, and the
constraint kinds: the distance links (stretch edges and bend links, one table) and
any row kinds (creases, glue, ...).  Every kind offers the solvers the same four
operations -- ``project`` (position-based sweeps), ``assemble`` (Gauss-Newton
residual and Jacobian rows), ``energy`` and ``pd_force`` (its part of a projective-
dynamics step) -- so a solver loops over ``model.kinds`` and never names a kind.
What a scene animates on a kind (targets, which rows are on) is in the Control.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from paperpbd.constraints import links as link_kernels
from paperpbd.constraints.base import RowConstraints
from paperpbd.core.topology import colour_links
from paperpbd.sheet import SheetModel


class Links:
    """Stretch edges then bend links of a sheet (constraints/links.py).

    Attributes:
        verts: (L, 2) int64 link end vertices; the first ``n_edges`` are mesh edges.
        rest: (L,) float64 rest lengths.  is_bend: (L,) bool.
        colour_ptr, order: a colouring in which links of one colour share no vertex.
    """

    name = "links"

    def __init__(self, sheet: SheetModel):
        self.sheet = sheet
        self.verts = sheet.links
        self.rest = sheet.link_rest_length
        self.is_bend = sheet.link_is_bend
        self.n_edges = sheet.n_edges
        self.colour_ptr, self.order = sheet.link_colour_ptr, sheet.link_order

    def stretch_only(self) -> Links:
        """The same table without its bend links (own colouring)."""
        out = Links.__new__(Links)
        e = self.n_edges
        out.sheet, out.n_edges = self.sheet, e
        out.verts = np.ascontiguousarray(self.verts[:e])
        out.rest = np.ascontiguousarray(self.rest[:e])
        out.is_bend = np.ascontiguousarray(self.is_bend[:e])
        out.colour_ptr, out.order = colour_links(out.verts, self.sheet.n_vertices)
        return out

    def __len__(self) -> int:
        return int(self.verts.shape[0])

    def project(self, x, inv_mass, lam, weight, iterations, target=None) -> None:
        """``iterations`` XPBD sweeps; stretch links hard, bend links with compliance
        1 / weight[bend] (one value for all bend links: ``weight`` is (L,))."""
        k = float(weight[self.n_edges]) if len(self) > self.n_edges else 0.0
        link_kernels.project_links_coloured(x, inv_mass, self.verts, self.rest, self.is_bend,
                                            1.0 / k if k > 0 else 0.0, self.colour_ptr,
                                            self.order, iterations, lam)

    def assemble(self, x, weight, dof, slots, data, grad, target=None) -> float:
        return link_kernels.assemble_links(x, self.verts, self.rest, self.is_bend, weight, dof,
                                           _link_slots(slots), data, grad)

    def add_geometric_stiffness(self, x, weight, slots, data) -> None:
        """data += the stretched stretch links' geometric stiffness (constraints/links.py
        ``add_geometric_stiffness``)."""
        link_kernels.add_geometric_stiffness(x, self.verts, self.rest, self.is_bend, weight,
                                             _link_slots(slots), data)

    def second_order(self, x, step, weight, dof, out) -> None:
        """out += J(x)^T W r2, r2 the links' length change beyond the linear over
        ``step`` (constraints/links.py ``links_second_order``)."""
        link_kernels.links_second_order(x, step, self.verts, self.rest, self.is_bend, weight,
                                        dof, out)

    def energy(self, x, weight, target=None) -> float:
        return link_kernels.links_energy(x, self.verts, self.rest, self.is_bend, weight)

    def pd_force(self, x, weight, row, force, target=None) -> tuple[float, float]:
        """Every link's pull toward its projection into ``force``; returns (PD energy,
        max edge strain)."""
        return link_kernels.accumulate_projections(x, self.verts, self.rest, self.is_bend,
                                                   weight, row, force)


def _link_slots(slots: np.ndarray) -> np.ndarray:
    """(L, 2, 2, 3, 3) generic vertex-block slots -> the (L, 4, 3, 3) (ii, jj, ij, ji)
    layout of the link kernel."""
    if slots.ndim == 4:
        return slots
    return np.ascontiguousarray(np.stack([slots[:, 0, 0], slots[:, 1, 1], slots[:, 0, 1],
                                          slots[:, 1, 0]], axis=1))


class Model:
    """The sheet, its material and its constraint kinds; immutable.

    Args:
        sheet: topology and rest state.
        bend_stiffness: weight k of the bend links (energy 0.5 k C^2; stretch is hard).
        rows: row constraint kinds (creases, glue, ...), each a RowConstraints.
    """

    def __init__(self, sheet: SheetModel, bend_stiffness: float = 0.05,
                 rows: tuple[RowConstraints, ...] = ()):
        self.sheet = sheet
        self.bend_stiffness = float(bend_stiffness)
        # bending off (a material bent by a row kind, e.g. the isometric energy): no
        # bend links at all, rather than links every solver loops over at weight 0
        # (PD weighed them at its own PD_BEND_WEIGHT whatever k, a bending the
        # material does not have)
        links = Links(sheet)
        self.links = links if self.bend_stiffness > 0 else links.stretch_only()
        mean_edge = float(np.mean(sheet.edge_rest_length)) if sheet.n_edges else 1.0
        self.rows = tuple(r if r.scale is not None else
                          dataclasses.replace(r, scale=np.full(len(r), mean_edge))
                          for r in rows if len(r))
        names = [r.name for r in self.rows]
        if len(set(names)) != len(names):
            raise ValueError(f"two row kinds share a name: {names}")

    @property
    def kinds(self) -> tuple:
        return (self.links, *self.rows)

    @property
    def n_vertices(self) -> int:
        return self.sheet.n_vertices

    @property
    def has_energy_rows(self) -> bool:
        """Whether a row kind is an energy, not a constraint (the isometric bending):
        the sheet bends by it (PD's edge weights and hybrid's patches depend on it)."""
        return any(kind.energy_only for kind in self.rows)

    def row(self, name: str) -> RowConstraints | None:
        for r in self.rows:
            if r.name == name:
                return r
        return None

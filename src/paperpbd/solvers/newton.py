"""Global Gauss-Newton (Levenberg-Marquardt) solver on the paper's least-squares energy.

E(x) = 0.5 * rho * sum_edges C^2 + 0.5 * k * sum_bend min(C, 0)^2, with grabbed
vertices eliminated and rho = STRETCH_PENALTY * max(1, k): stretch is a stiff
penalty, so at convergence edge strain sits orders of magnitude below the bend
compression that balances it.  Every iteration solves one sparse linear system,
which propagates a correction across the whole sheet at once (the global error
local sweeps cannot remove), then POLISH_SWEEPS hard stretch-only Gauss-Seidel
sweeps remove what the penalty leaves (its strain floor, ~1e-7) and the local error
of very short or sliver edges, whose absolute length errors the least-squares
energy barely sees.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import splu

from paperpbd.sheet import SheetModel
from paperpbd.solvers import kernels
from paperpbd.solvers.base import Solver

STRETCH_PENALTY = 1e7
POLISH_SWEEPS = 2
STALLED_SWEEPS = 20


class GaussNewtonSolver(Solver):
    name = "newton"

    def __init__(self, sheet: SheetModel, bend_stiffness: float = 0.05):
        super().__init__(sheet, bend_stiffness)
        self.w_bend = max(self.bend_stiffness, 0.0)
        self.w_stretch = STRETCH_PENALTY * max(1.0, self.w_bend)
        # uniform weights on absolute length errors: weighting by strain, (mean edge /
        # L_e)^2, was tried for sliver meshes and made their drags worse (its conditioning)
        self.weight = np.where(sheet.link_is_bend, self.w_bend, self.w_stretch)
        self._links = sheet.links
        self._rest = sheet.link_rest_length
        self._is_bend = sheet.link_is_bend
        self.damping = 1e-6
        from paperpbd.sheet import colour_links

        self._edge_ptr, self._edge_order = colour_links(sheet.edges, sheet.n_vertices)
        self._edge_lam = np.zeros(sheet.n_edges)
        self._no_bend = np.zeros(sheet.n_edges, dtype=bool)
        self.set_grabbed(np.zeros(0, np.int64))

    def set_grabbed(self, grabbed: np.ndarray) -> None:
        super().set_grabbed(grabbed)
        n = self.sheet.n_vertices
        free = self.inv_mass > 0
        self.dof = -np.ones(n, np.int64)
        self.dof[free] = 3 * np.arange(int(free.sum()))
        self.n_dof = 3 * int(free.sum())
        self._slots = None  # the sparsity pattern, built at the first iteration that needs it


    def _build_pattern(self) -> None:
        links, dof = self._links, self.dof
        li, lj = dof[links[:, 0]], dof[links[:, 1]]
        r3 = np.arange(3)
        # block b of link k: (row vertex dof, col vertex dof)
        blocks = [(li, li), (lj, lj), (li, lj), (lj, li)]
        rows = np.empty((links.shape[0], 4, 3, 3), np.int64)
        cols = np.empty_like(rows)
        valid = np.empty((links.shape[0], 4), bool)
        for b, (ro, co) in enumerate(blocks):
            rows[:, b] = ro[:, None, None] + r3[None, :, None]
            cols[:, b] = co[:, None, None] + r3[None, None, :]
            valid[:, b] = (ro >= 0) & (co >= 0)
        nd = max(self.n_dof, 1)
        diag = np.arange(self.n_dof)
        keys_all = rows * nd + cols
        keys = np.concatenate([keys_all[np.broadcast_to(valid[:, :, None, None],
                                                        rows.shape)], diag * nd + diag])
        uniq, inv = np.unique(keys, return_inverse=True)
        inv = inv.ravel()
        slots = -np.ones(rows.shape, np.int64)
        mask = np.broadcast_to(valid[:, :, None, None], rows.shape)
        slots[mask] = inv[: int(mask.sum())]
        self._slots = slots
        self._diag_slot = inv[int(mask.sum()):]
        r = uniq // nd
        self._indices = (uniq % nd).astype(np.int32)
        self._indptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=self.n_dof))])\
            .astype(np.int32)
        self._data = np.zeros(uniq.shape[0])
        self._grad = np.zeros(self.n_dof)

    def energy(self, x: np.ndarray) -> float:
        return kernels.link_energy(x, self._links, self._rest, self._is_bend, self.weight)

    def iterate(self, x: np.ndarray, iterations: int, tolerance: float = 0.0) -> int:
        if self.n_dof == 0:
            return 0
        free = self.dof >= 0
        done = 0
        edges, erest = self.sheet.edges, self.sheet.edge_rest_length
        if self._slots is None:
            self._build_pattern()
        for _ in range(int(iterations)):
            if tolerance > 0 and kernels.max_strain(x, edges, erest) < tolerance:
                break
            e0 = kernels.assemble_gauss_newton(x, self._links, self._rest, self._is_bend,
                                               self.weight, self.dof, self._slots,
                                               self._data, self._grad)
            diag = self._data[self._diag_slot].copy()
            scale = float(diag.mean()) if diag.size else 1.0
            accepted = False
            for _attempt in range(8):
                self._data[self._diag_slot] = diag + self.damping * scale
                h = csc_matrix((self._data, self._indices, self._indptr),
                               shape=(self.n_dof, self.n_dof))
                step = splu(h, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                            options={"SymmetricMode": True}).solve(-self._grad)
                trial = x.copy()
                trial[free] += step.reshape(-1, 3)
                e1 = self.energy(trial)
                if e1 <= e0:
                    x[:] = trial
                    self.damping = max(self.damping / 3.0, 1e-12)
                    accepted = True
                    break
                self.damping = min(self.damping * 10.0, 1e6)
            # at the penalty's floor Gauss-Newton cannot lower the energy any more; the
            # hard sweeps still lower the strain, so they run either way
            self._polish(x, POLISH_SWEEPS if accepted else STALLED_SWEEPS)
            done += 1
        return done

    def _polish(self, x: np.ndarray, sweeps: int) -> None:
        kernels.project_links_coloured(x, self.inv_mass, self.sheet.edges,
                                       self.sheet.edge_rest_length, self._no_bend, 0.0,
                                       self._edge_ptr, self._edge_order, sweeps,
                                       self._edge_lam)

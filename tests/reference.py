"""Plain numpy references for the numba kernels (the kernels are tested against these)."""

import numpy as np


def project_links(x, inv_mass, links, rest, is_bend, bend_compliance, iterations, lam, order=None):
    """Gauss-Seidel XPBD over links in ``order`` (default: link order), written plainly."""
    x = x.copy()
    lam = lam.copy()
    order = np.arange(len(links)) if order is None else order
    for _ in range(iterations):
        for k in order:
            i, j = links[k]
            d = x[i] - x[j]
            length = np.linalg.norm(d)
            w = inv_mass[i] + inv_mass[j]
            if length == 0 or w == 0:
                continue
            c = length - rest[k]
            if is_bend[k] and c >= 0 and lam[k] <= 0:
                continue  # a bend link never pulls
            alpha = bend_compliance if is_bend[k] else 0.0
            dlam = (-c - alpha * lam[k]) / (w + alpha)
            if is_bend[k]:
                dlam = max(dlam, -lam[k])
            lam[k] += dlam
            x[i] += inv_mass[i] * dlam * d / length
            x[j] -= inv_mass[j] * dlam * d / length
    return x, lam


def gauss_newton_energy(x, links, rest, is_bend, weight):
    c = np.linalg.norm(x[links[:, 0]] - x[links[:, 1]], axis=1) - rest
    c = np.where(is_bend, np.minimum(c, 0), c)
    return 0.5 * np.sum(weight * c ** 2)

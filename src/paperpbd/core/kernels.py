"""Numba kernels of the shared low layer: flat arrays in, outputs last."""

from __future__ import annotations

import numba as nb
import numpy as np

import paperpbd.core.jit  # noqa: F401 - the thread settings, before any kernel runs


@nb.njit(cache=True)
def greedy_link_colours(links, n_vertices):
    """(L,) int64 colour of each link (L, 2) such that links sharing a vertex differ;
    greedy, in link order."""
    n_links = links.shape[0]
    degree = np.zeros(n_vertices, np.int64)
    for k in range(n_links):
        degree[links[k, 0]] += 1
        degree[links[k, 1]] += 1
    max_colours = 2 * max(1, degree.max()) + 1
    used = np.zeros((n_vertices, max_colours), np.bool_)
    colour = np.empty(n_links, np.int64)
    for k in range(n_links):
        i = links[k, 0]
        j = links[k, 1]
        c = 0
        while used[i, c] or used[j, c]:
            c += 1
        colour[k] = c
        used[i, c] = True
        used[j, c] = True
    return colour

import numpy as np
import pytest

import paperpbd as pp
from paperpbd.constraints import links as link_kernels
from paperpbd.model import Model
from paperpbd.solvers import kernels
from paperpbd.solvers.newton import GaussNewtonSolver
from tests import reference


def _random_state(sheet, rng, amp=0.05):
    x = sheet.flat_positions() + amp * rng.standard_normal((sheet.n_vertices, 3))
    inv_mass = np.ones(sheet.n_vertices)
    inv_mass[[0, 7]] = 0.0
    return x, inv_mass


def test_sequential_kernel_matches_numpy_reference(rng):
    sheet = pp.SheetModel(pp.patterns.rectangle(1, 0.5, 6, 3))
    x, w = _random_state(sheet, rng)
    lam = np.zeros(len(sheet.links))
    ref_x, ref_lam = reference.project_links(x, w, sheet.links, sheet.link_rest_length,
                                             sheet.link_is_bend, 20.0, 5, lam)
    got_x, got_lam = x.copy(), lam.copy()
    link_kernels.project_links_sequential(got_x, w, sheet.links, sheet.link_rest_length,
                                     sheet.link_is_bend, 20.0, 5, got_lam)
    assert np.abs(got_x - ref_x).max() < 1e-12
    assert np.abs(got_lam - ref_lam).max() < 1e-10
    assert np.abs(got_x - x).max() > 1e-3  # the sweep did something


@pytest.mark.parametrize("min_parallel", [0, link_kernels.PARALLEL_MIN_LINKS])
def test_coloured_kernel_matches_reference_in_colour_order(rng, min_parallel):
    """Both branches: every colour in parallel (0) and the one-thread default."""
    sheet = pp.SheetModel(pp.patterns.rectangle(1, 0.5, 8, 4))
    x, w = _random_state(sheet, rng)
    lam = np.zeros(len(sheet.links))
    ref_x, _ = reference.project_links(x, w, sheet.links, sheet.link_rest_length,
                                       sheet.link_is_bend, 20.0, 3, lam, order=sheet.link_order)
    got = x.copy()
    link_kernels.project_links_coloured(got, w, sheet.links, sheet.link_rest_length,
                                   sheet.link_is_bend, 20.0, sheet.link_colour_ptr,
                                   sheet.link_order, 3, lam.copy(), min_parallel)
    assert np.abs(got - ref_x).max() < 1e-12


def test_colouring_is_proper():
    sheet = pp.SheetModel(pp.patterns.sector(1, 200, 6))
    ptr, order = sheet.link_colour_ptr, sheet.link_order
    for c in range(sheet.n_colours):
        v = sheet.links[order[ptr[c]:ptr[c + 1]]].ravel()
        assert len(np.unique(v)) == len(v)
    assert sorted(order.tolist()) == list(range(len(sheet.links)))


def _one_bend_link():
    # a hinge: two triangles sharing edge (0, 1); bend link between 2 and 3
    rest = np.array([[0, 0], [1, 0], [0.5, 0.5], [0.5, -0.5]], float)
    tri = np.array([[0, 1, 2], [1, 0, 3]])
    return pp.SheetModel(pp.Pattern.from_arrays(rest, tri))


def test_bend_links_push_but_never_pull():
    sheet = _one_bend_link()
    bend = np.flatnonzero(sheet.link_is_bend)
    assert len(bend) == 1
    links = sheet.links[bend]
    rest = sheet.link_rest_length[bend]
    is_bend = sheet.link_is_bend[bend]
    w = np.ones(4)
    # extended: 2 and 3 pulled apart beyond rest -> a bend link must not pull them back
    x = np.column_stack([sheet.rest, np.zeros(4)])
    x[2, 1] += 0.3
    x[3, 1] -= 0.3
    out = x.copy()
    link_kernels.project_links_sequential(out, w, links, rest, is_bend, 0.0, 10, np.zeros(1))
    assert np.array_equal(out, x)
    # compressed (folded about the hinge): it pushes them apart to the rest length
    x = np.column_stack([sheet.rest, np.zeros(4)])
    x[2] = [0.5, 0.3, 0.4]
    x[3] = [0.5, -0.3, 0.4]
    out = x.copy()
    link_kernels.project_links_sequential(out, w, links, rest, is_bend, 0.0, 10, np.zeros(1))
    assert abs(np.linalg.norm(out[2] - out[3]) - rest[0]) < 1e-12


def test_gauss_newton_ignores_extended_bend_links():
    sheet = _one_bend_link()
    solver = GaussNewtonSolver(Model(sheet, bend_stiffness=1.0))
    x = np.column_stack([sheet.rest, np.zeros(4)])
    x[2, 1] += 0.3
    x[3, 1] -= 0.3
    e = solver.energy(x)
    ref = reference.gauss_newton_energy(x, sheet.links, sheet.link_rest_length,
                                        sheet.link_is_bend, solver.link_weight)
    stretch_only = 0.5 * np.sum(solver.link_weight[:sheet.n_edges] * (
        np.linalg.norm(x[sheet.edges[:, 0]] - x[sheet.edges[:, 1]], axis=1)
        - sheet.edge_rest_length) ** 2)
    assert np.isclose(e, ref) and np.isclose(e, stretch_only)


def test_max_strain_kernel(rng):
    sheet = pp.SheetModel(pp.patterns.rectangle(1, 1, 5, 5))
    x = sheet.flat_positions() * 1.01
    assert np.isclose(link_kernels.max_strain(x, sheet.edges, sheet.edge_rest_length), 0.01)
    x[3, 0] = np.nan
    assert np.isnan(link_kernels.max_strain(x, sheet.edges, sheet.edge_rest_length))


def test_shepard_spread_matches_numpy(rng):
    sheet = pp.SheetModel(pp.patterns.rectangle(1, 0.5, 8, 4))
    x = sheet.flat_positions()
    src = np.array([0, 5, 17])
    moves = rng.standard_normal((3, 3))
    verts = np.arange(0, sheet.n_vertices, 2)
    got = x.copy()
    kernels.shepard_spread(got, verts, sheet.rest, np.ascontiguousarray(sheet.rest[src]), moves,
                           0.01)
    d2 = ((sheet.rest[verts, None] - sheet.rest[src][None]) ** 2).sum(2)
    w = 1.0 / (d2 + 0.01)
    want = x.copy()
    want[verts] += (w @ moves) / w.sum(1, keepdims=True)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)


def test_links_second_order_is_the_length_change_beyond_the_linear(rng):
    """links_second_order adds J(x)^T W r2 with r2 = C(x + s) - C(x) - J(x) s for each
    link active at x; a small turn of a link stretches it by |s_perp|^2 / (2 L)."""
    sheet = pp.SheetModel(pp.patterns.rectangle(1, 0.5, 4, 2))
    x, _ = _random_state(sheet, rng, amp=0.02)
    step = 0.01 * rng.standard_normal(x.shape)
    n = sheet.n_vertices
    dof = 3 * np.arange(n, dtype=np.int64)
    dof[[0, 3]] = -1  # grabbed: no rows
    weight = rng.uniform(0.5, 2.0, len(sheet.links))
    got = np.zeros(3 * n)
    link_kernels.links_second_order(x, step, sheet.links, sheet.link_rest_length,
                                    sheet.link_is_bend, weight, dof, got)
    want = np.zeros((n, 3))
    for k, (i, j) in enumerate(sheet.links):
        d = x[i] - x[j]
        length = np.linalg.norm(d)
        if sheet.link_is_bend[k] and length >= sheet.link_rest_length[k]:
            continue  # a stretched bend link is inactive
        u = d / length
        ds = step[i] - step[j]
        r2 = np.linalg.norm(d + ds) - length - u @ ds
        want[i] += weight[k] * r2 * u
        want[j] -= weight[k] * r2 * u
    want[[0, 3]] = 0.0
    assert np.abs(got - want.ravel()).max() < 1e-14
    assert np.abs(got).max() > 0
    # one link turned by a small perpendicular step: r2 = |s|^2 / (2 L) to third order
    pair = np.array([[0, 1]], np.int64)
    y = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]])
    s = np.array([[0.0, 0.0, 0.0], [0.0, 1e-3, 0.0]])
    out = np.zeros(6)
    link_kernels.links_second_order(y, s, pair, np.array([0.3]), np.array([False]),
                                    np.ones(1), np.array([0, 3], np.int64), out)
    assert abs(out[3] - 1e-6 / 0.6) < 1e-11  # at vertex 1: -r2 along (x_0 - x_1) / L


def test_geometric_stiffness_is_the_hessians_missing_part_for_stretched_links(rng):
    """add_geometric_stiffness adds, for a stretched stretch link, exactly what the
    Hessian of 0.5 w C^2 has beyond Gauss-Newton's w J^T J (checked by differences of
    the analytic gradient), and nothing for compressed or bend links."""
    from paperpbd.constraints.links import add_geometric_stiffness

    pair = np.array([[0, 1]], np.int64)
    slots = np.arange(36, dtype=np.int64).reshape(1, 4, 3, 3)  # (ii, jj, ij, ji)
    x = np.array([[0.0, 0.0, 0.0], [0.3, 0.1, -0.2]])
    length = np.linalg.norm(x[0] - x[1])
    w = 2.0

    def grad(y, rest):
        d = y[0] - y[1]
        n = np.linalg.norm(d)
        return w * (n - rest) * d / n  # d/dx_0 of 0.5 w C^2

    for rest, is_bend, want_nonzero in ((0.9 * length, False, True),
                                        (1.1 * length, False, False),
                                        (0.9 * length, True, False)):
        data = np.zeros(36)
        add_geometric_stiffness(x, pair, np.array([rest]), np.array([is_bend]),
                                np.array([w]), slots, data)
        ii = data[:9].reshape(3, 3)
        if not want_nonzero:
            assert not data.any()
            continue
        h = 1e-6
        full = np.zeros((3, 3))
        for s in range(3):  # the (0, 0) block of the true Hessian, central differences
            e = np.zeros((2, 3))
            e[0, s] = h
            full[:, s] = (grad(x + e, rest) - grad(x - e, rest)) / (2 * h)
        u = (x[0] - x[1]) / length
        assert np.abs(ii - (full - w * np.outer(u, u))).max() < 1e-6
        assert np.allclose(data[9:18], data[:9]) and np.allclose(data[18:], -np.tile(data[:9], 2))


def test_step_free_rows_matches_numpy():
    from paperpbd.solvers.kernels import step_free_rows

    rng = np.random.default_rng(3)
    x = rng.normal(size=(50, 3))
    free = np.sort(rng.choice(50, 30, replace=False)).astype(np.int64)
    step = rng.normal(size=(30, 3))
    force = rng.normal(size=(30, 3))
    expected = x.copy()
    expected[free] += step
    out = np.zeros_like(x)
    grabbed = np.setdiff1d(np.arange(50), free)
    for metric in (True, False):
        h = np.full_like(x, 7.0)
        step_free_rows(x, step, force, free, out, h, metric)
        np.testing.assert_allclose(out, expected, rtol=1e-15, atol=1e-15)
        np.testing.assert_array_equal(h[free], force if metric else out[free] - x[free])
        assert (h[grabbed] == 7.0).all()  # the other rows as they were


def test_entry_slots_are_numpys_masked_assignment():
    rng = np.random.default_rng(0)
    valid = rng.random((50, 4)) < 0.7
    block_slot = rng.integers(0, 1000, (30, 3, 3))
    block = rng.integers(0, 30, int(valid.sum()))
    want = -np.ones((50, 4, 3, 3), np.int64)
    want[valid] = block_slot[block]
    got = kernels.entry_slots(valid.ravel(), block_slot, block).reshape(want.shape)
    assert np.array_equal(got, want)


def test_stretch_laplacian_is_numpys_bincount_over_the_stretch_links_diagonals():
    rng = np.random.default_rng(1)
    slots = rng.integers(-1, 200, (40, 4, 3, 3))
    is_bend = rng.random(40) < 0.4
    r3 = np.arange(3)
    at = slots[:, :, r3, r3][~is_bend]
    sign = np.broadcast_to(np.array([1.0, 1.0, -1.0, -1.0])[None, :, None], at.shape)
    valid = at >= 0
    want = np.bincount(at[valid], sign[valid], minlength=250)
    assert np.array_equal(kernels.stretch_laplacian(slots, is_bend, 250), want)

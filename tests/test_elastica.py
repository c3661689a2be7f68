"""The elastica reference itself (tests/elastica.py): its ends, its length, its
symmetry, and the shape against a direct integration of EI theta'' + P sin theta = 0."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from tests.elastica import elastica_modulus, end_angle, pinned_elastica


def test_ends_are_pinned_at_eighty_percent_of_the_length():
    for length in (1.0, 2.5):
        p = pinned_elastica(length, 0.2, n=101)
        np.testing.assert_allclose(p[0], [0.0, 0.0], atol=1e-14)
        np.testing.assert_allclose(p[-1], [0.8 * length, 0.0], atol=1e-12 * length)
        assert (p[1:-1, 1] > 0).all()  # one arch, no crossing


def test_arc_length_is_the_strip_length():
    p = pinned_elastica(1.0, 0.2, n=20001)
    polyline = np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
    assert polyline == pytest.approx(1.0, rel=1e-8)
    # and every point is parametrised by arc length: unit speed
    s = np.linspace(1e-3, 1 - 1e-3, 2001)  # on the strip: s +- h stays in [0, L]
    h = 1e-6
    speed = np.linalg.norm(pinned_elastica(s=s + h) - pinned_elastica(s=s - h), axis=1) / (2 * h)
    np.testing.assert_allclose(speed, 1.0, atol=1e-7)


def test_symmetric_about_the_middle():
    s = np.linspace(0, 1, 501)
    p, q = pinned_elastica(s=s), pinned_elastica(s=1.0 - s)
    np.testing.assert_allclose(q[:, 0], 0.8 - p[:, 0], atol=1e-12)
    np.testing.assert_allclose(q[:, 1], p[:, 1], atol=1e-12)
    assert np.argmax(p[:, 1]) == 250


def test_shape_matches_a_direct_integration_of_the_elastica_equation():
    """theta'' = -(1 / lambda^2) sin theta from theta(0) = alpha, theta'(0) = 0 (pinned:
    no moment), lambda = L / (2 K): independent of the elliptic-function closed form."""
    m = elastica_modulus(0.2)
    lam = 1.0 / (2.0 * ellipk(m))
    alpha = end_angle(0.2)

    def rhs(_s, z):
        theta, dtheta, _x, _y = z
        return [dtheta, -np.sin(theta) / lam ** 2, np.cos(theta), np.sin(theta)]

    s = np.linspace(0, 1, 201)
    sol = solve_ivp(rhs, (0, 1), [alpha, 0.0, 0.0, 0.0], t_eval=s, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(np.column_stack([sol.y[2], sol.y[3]]), pinned_elastica(s=s),
                               atol=1e-9)
    assert sol.y[1, -1] == pytest.approx(0.0, abs=1e-8)  # no moment at the far end either
    assert sol.y[0, -1] == pytest.approx(-alpha, abs=1e-9)


def test_small_compression_approaches_the_sine_arch():
    """For d = (1 - c) L with small c, the first mode is y = a sin(pi x / d) with
    a = (2 d / pi) sqrt(c) to leading order (the arch's extra length is pi^2 a^2 / 4 d)."""
    c = 1e-4
    p = pinned_elastica(1.0, c, n=401)
    d = 1.0 - c
    a = 2 * d / np.pi * np.sqrt(c)
    np.testing.assert_allclose(p[:, 1], a * np.sin(np.pi * p[:, 0] / d), atol=2e-3 * a)


def test_bad_compression_is_refused():
    with pytest.raises(ValueError, match="compression"):
        elastica_modulus(1.2)


def test_incomplete_integral_against_quadrature():
    from scipy.integrate import quad

    from tests.elastica import incomplete_e

    m = elastica_modulus(0.2)
    for phi in (-1.3, 0.0, 0.4, 1.10225389, np.pi / 2):
        exact = quad(lambda t: np.sqrt(1 - m * np.sin(t) ** 2), 0, phi, epsabs=1e-14)[0]
        assert incomplete_e(phi, m) == pytest.approx(exact, abs=1e-13)

"""The exact Euler elastica of a strip compressed between pinned (hinged) ends, first
buckling mode, from the elliptic-integral solution: an independent reference for
the isometric bending kind (issue 13: "shape within 1e-2 of the sheet length").

The centreline's tangent angle theta(s) obeys EI theta'' + P sin theta = 0 with
zero moment (theta' = 0) at both pinned ends.  With lambda = sqrt(EI / P),
u = s / lambda and modulus k = sin(alpha / 2) (alpha: the end angle),

    sin(theta / 2) = k sn(u + K, k),
    x(s) = lambda (2 (E(am(u + K), k) - E(k)) - u),
    y(s) = -2 k lambda cn(u + K, k),

K, E the complete elliptic integrals.  The first mode spans u in [0, 2K]:
L = 2 K lambda, end-to-end distance lambda (4 E - 2 K), so the compression fixes k
through 2 E(k) / K(k) - 1 = d / L.  (Timoshenko and Gere, Theory of Elastic
Stability, 2nd ed. 1961, section 2.7; Love, Mathematical Theory of Elasticity,
sections 262-263.)  The shape does not depend on the stiffness.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipj, ellipk, elliprd, elliprf


def elastica_modulus(compression: float) -> float:
    """m = k^2 of the pinned elastica whose ends are (1 - compression) L apart."""
    if not 0.0 < compression < 1.0:
        raise ValueError(f"compression must be in (0, 1), got {compression}")
    ratio = 1.0 - compression
    # 2 E / K - 1 falls from 1 (m = 0, straight) to -1 (m -> 1, the ends cross over)
    return brentq(lambda m: 2.0 * ellipe(m) / ellipk(m) - 1.0 - ratio, 1e-14, 1.0 - 1e-14,
                  xtol=1e-15, rtol=1e-15)


def pinned_elastica(length: float = 1.0, compression: float = 0.2, n: int = 201,
                    s: np.ndarray | None = None) -> np.ndarray:
    """(n, 2) points (x, y) of the centreline at arc lengths ``s`` in [0, length]
    (default n evenly spaced): from (0, 0) to ((1 - compression) length, 0), bulging
    to y > 0, first mode (one arch, symmetric about x = d / 2)."""
    m = elastica_modulus(compression)
    k, kk, ee = np.sqrt(m), ellipk(m), ellipe(m)
    lam = length / (2.0 * kk)
    s = np.linspace(0.0, length, n) if s is None else np.asarray(s, dtype=np.float64)
    u = s / lam
    sn, cn, _dn, _ph = ellipj(u + kk, m)
    # E(am(u + K)) - E(k) = E(k) - E(pi - am, k), am(u + K) in [pi/2, 3pi/2]
    psi = np.pi - np.mod(np.arctan2(sn, cn), 2.0 * np.pi)
    x = lam * (2.0 * (ee - incomplete_e(psi, m)) - u)
    y = -2.0 * k * lam * cn
    return np.column_stack([x, y])


def incomplete_e(phi: np.ndarray, m: float) -> np.ndarray:
    """E(phi | m) for |phi| <= pi/2 by Carlson's symmetric integrals (DLMF 19.25.9):
    sin R_F(c^2, 1 - m s^2, 1) - (m / 3) s^3 R_D(c^2, 1 - m s^2, 1).  Not scipy's
    ellipeinc: it returns isolated wrong values (1.1605 for 1.0673 at phi =
    1.10225389, m = 0.19473), which put one point of the curve 0.056 off."""
    phi = np.asarray(phi, dtype=np.float64)
    sn, cs = np.sin(phi), np.cos(phi)
    c2, d2 = cs * cs, 1.0 - m * sn * sn
    return sn * elliprf(c2, d2, 1.0) - m / 3.0 * sn ** 3 * elliprd(c2, d2, 1.0)


def end_angle(compression: float = 0.2) -> float:
    """alpha: the angle of the centreline to the chord at each pinned end (radians)."""
    return 2.0 * np.arcsin(np.sqrt(elastica_modulus(compression)))


def creased_strip_fold_angle(bend: float, crease: float, target: float, length: float = 1.0,
                             span: float = 0.8, n: int = 200) -> float:
    """Fold angle (radians) at the crease across the middle of a strip whose ends are
    pinned ``span`` apart: the crease's energy 0.5 crease (theta - target)^2 against the
    bending energy 0.5 bend integral phi'(s)^2 ds over the strip (bend = D times the
    width), the strip inextensible.  Each arm is a planar rod with a free (pinned,
    moment-free) end; by symmetry one arm of n segments of tangent angle phi_i is
    solved with the arms meeting at the crease at theta = 2 phi_n.  The limits: theta
    -> target as bend -> 0, and straight arms, theta = 2 arccos(span / length), as
    bend -> infinity.  A discrete rod, not an elliptic-integral solution: its error is
    O(1 / n), 0.013 degrees between n = 200 and 400 (at bend 0.3, crease 2.5), far
    below what the test compares."""
    from scipy.optimize import minimize

    ds = 0.5 * length / n

    def energy(phi):
        return bend * np.sum(np.diff(phi) ** 2) / ds + 0.5 * crease * (2 * phi[-1] - target) ** 2

    def gradient(phi):
        d = 2.0 * bend * np.diff(phi) / ds
        g = np.zeros_like(phi)
        g[:-1] -= d
        g[1:] += d
        g[-1] += 2.0 * crease * (2 * phi[-1] - target)
        return g

    span_of_arm = {"type": "eq", "fun": lambda p: np.sum(np.cos(p)) * ds - 0.5 * span,
                   "jac": lambda p: -np.sin(p) * ds}
    res = minimize(energy, np.full(n, np.arccos(span / length)), jac=gradient,
                   constraints=[span_of_arm], method="SLSQP",
                   options={"maxiter": 1000, "ftol": 1e-14})
    if not res.success:
        raise RuntimeError(f"creased strip reference did not converge: {res.message}")
    return 2.0 * float(res.x[-1])

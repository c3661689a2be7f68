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


def crease_reference(x, hinge, rest_length, target, unsigned=False):
    """Fold angle, residual and gradient (4, 3) of one crease hinge (i, j, k, l),
    written from Bridson, Marino & Fedkiw 2003 (eq. 4-7) with their names:
    x3 = x_i, x4 = x_j the hinge, x1 = x_k, x2 = x_l the wings.  The angle comes from
    arccos and a sign test (a different formula from the kernel's atan2); valley > 0."""
    x1, x2, x3, x4 = (np.asarray(x[v], float) for v in (hinge[2], hinge[3], hinge[0], hinge[1]))
    n1 = np.cross(x1 - x3, x1 - x4)
    n2 = np.cross(x2 - x4, x2 - x3)
    e = x4 - x3
    el = np.linalg.norm(e)
    cosang = np.dot(n1, n2) / (np.linalg.norm(n1) * np.linalg.norm(n2))
    ang = np.arccos(np.clip(cosang, -1.0, 1.0))
    # valley: wing x2 risen to the printed side of triangle 1, i.e. along +n1
    if np.dot(x2 - x3, n1) < 0:
        ang = -ang
    u1 = el * n1 / np.dot(n1, n1)
    u2 = el * n2 / np.dot(n2, n2)
    u3 = (np.dot(x1 - x4, e) / el * n1 / np.dot(n1, n1)
          + np.dot(x2 - x4, e) / el * n2 / np.dot(n2, n2))
    u4 = (-np.dot(x1 - x3, e) / el * n1 / np.dot(n1, n1)
          - np.dot(x2 - x3, e) / el * n2 / np.dot(n2, n2))
    grad = np.array([u3, u4, u1, u2])  # ordered as the hinge (i, j, k, l)
    if unsigned:
        c = rest_length * (abs(ang) - abs(target))
        grad = grad * (1.0 if ang >= 0 else -1.0)
    else:
        d = (ang - target + np.pi) % (2 * np.pi) - np.pi
        c = rest_length * d
    return ang, c, rest_length * grad


def triangle_intersection_area(t1, t2):
    """Area of the intersection of two 2D triangles (3, 2), by Sutherland-Hodgman
    clipping of t1 against each edge of t2 (both made counter-clockwise first)."""
    def ccw(t):
        t = np.asarray(t, float)
        d1, d2 = t[1] - t[0], t[2] - t[0]
        return t if d1[0] * d2[1] - d1[1] * d2[0] > 0 else t[::-1]

    def side(p, a, b):
        return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])

    poly = list(ccw(t1))
    clip = ccw(t2)
    for k in range(3):
        a, b = clip[k], clip[(k + 1) % 3]
        out = []
        for q in range(len(poly)):
            p, r = poly[q], poly[(q + 1) % len(poly)]
            sp, sr = side(p, a, b), side(r, a, b)
            if sp >= 0:
                out.append(p)
            if (sp >= 0) != (sr >= 0):
                out.append(p + (r - p) * (sp / (sp - sr)))
        poly = out
        if not poly:
            return 0.0
    x = np.array([p[0] for p in poly])
    y = np.array([p[1] for p in poly])
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))

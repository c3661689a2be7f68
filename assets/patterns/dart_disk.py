"""Write dart_disk.obj: a disk with V-shaped darts cut from its rim (the Fig. 14 scene).

Closing every dart (joining its two rim corners, the apex at its tip) turns the disk
into a dome, as the darts of a papercraft head do.  Run from anywhere:
``python assets/patterns/dart_disk.py``; the output lies next to this script.

Layout: an inner disk of radius r0 meshed on rings (a fan at the centre) and K petals
between the darts, each meshed on the same rings with m angular cells.  The dart
edges are straight lines from the tips (on the ring r0), so each dart is a sector
corner of the sheet and the cone that closes it has straight glued edges.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def dart_disk(k: int = 5, m: int = 6, r0: float = 0.45, half_angle_deg: float = 12.0,
              n_inner: int = 4, n_outer: int = 5) -> tuple[np.ndarray, np.ndarray, list]:
    """(rest (N, 2), triangles (M, 3), darts [(tip, rim vertex before, rim vertex after)])."""
    delta = np.radians(half_angle_deg)
    tips = 2 * np.pi * np.arange(k) / k
    pts, tris = [[0.0, 0.0]], []
    # inner rings: k * m points each at the angles of the tip ring
    ang = 2 * np.pi * np.arange(k * m) / (k * m)
    inner = []
    for j in range(1, n_inner + 1):
        r = r0 * j / n_inner
        inner.append(len(pts) + np.arange(k * m))
        pts += np.stack([r * np.cos(ang), r * np.sin(ang)], 1).tolist()
    for i in range(k * m):
        tris.append([0, inner[0][i], inner[0][(i + 1) % (k * m)]])
    for j in range(n_inner - 1):
        lo, hi = inner[j], inner[j + 1]
        for i in range(k * m):
            i2 = (i + 1) % (k * m)
            tris += [[lo[i], hi[i], hi[i2]], [lo[i], hi[i2], lo[i2]]]

    def edge_angle(tip, side, r):
        """Polar angle where the dart edge from tip `tip` (side +1 / -1) meets radius r."""
        t = r0 * np.array([np.cos(tip), np.sin(tip)])
        w = np.array([np.cos(tip + side * delta), np.sin(tip + side * delta)])
        s = -t @ w + np.sqrt((t @ w) ** 2 - t @ t + r * r)
        p = t + s * w
        return np.arctan2(p[1], p[0])

    darts = []
    rim_first, rim_last = {}, {}
    for p in range(k):
        t0, t1 = tips[p], tips[(p + 1) % k]
        prev = inner[-1][(p * m + np.arange(m + 1)) % (k * m)]
        for j in range(1, n_outer + 1):
            r = r0 + (1 - r0) * j / n_outer
            a0 = edge_angle(t0, +1, r)
            a1 = edge_angle(t1, -1, r)
            a1 = a1 + 2 * np.pi * np.ceil((a0 - a1) / (2 * np.pi))
            aa = np.linspace(a0, a1, m + 1)
            row = len(pts) + np.arange(m + 1)
            pts += np.stack([r * np.cos(aa), r * np.sin(aa)], 1).tolist()
            for i in range(m):
                tris += [[prev[i], row[i], row[i + 1]], [prev[i], row[i + 1], prev[i + 1]]]
            prev = row
        rim_first[p], rim_last[p] = int(prev[0]), int(prev[-1])
    for d in range(k):
        tip = int(inner[-1][d * m])
        darts.append((tip, rim_last[(d - 1) % k], rim_first[d]))
    return np.array(pts), np.array(tris, dtype=np.int64), darts


def write_obj(path: Path, rest: np.ndarray, tris: np.ndarray) -> None:
    lines = ["# dart_disk.py: a disk with darts (paperpbd Fig. 14 scene)"]
    lines += [f"v {x:.12g} {y:.12g} 0" for x, y in rest]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in tris]
    path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    rest, tris, darts = dart_disk()
    out = Path(__file__).with_name("dart_disk.obj")
    write_obj(out, rest, tris)
    print(f"{out}: {len(rest)} vertices, {len(tris)} triangles")
    for tip, a, b in darts:
        print(f"dart tip {rest[tip].round(6).tolist()}  a {rest[a].round(6).tolist()}  "
              f"b {rest[b].round(6).tolist()}")

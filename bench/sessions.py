"""User-like point-grab sessions on Triangle-meshed shapes, through the Simulator's
defaults (``Simulator(sheet)``: ``auto``, each frame's own budget), then a solve.

    python bench/sessions.py [--vertices 5000] [--shapes blob,ring] [--scenarios jump]
                             [--seeds 0,1] [--isometric 0.1]

prints a markdown table, one row per shape, scenario and seed: the frames' p50 and
max time and their worst strain, how many frames ended over 1e-3 or with a grab off
its target, the largest angle between neighbouring faces after any frame, and the
``solve(1e-6)`` after them (iterations, time, final max strain).
The drags of bench/meshes.py are one motion each; these are what a user does with the
same grabs: lift one point, carry one of two, pinch three together, let go of one
and drag another, drop a grab far off in one frame.  Every target stays within the
paper's reach (no taut sheet: the held targets are the targets).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench.cases import ISOMETRIC_PAPER, piece_from  # noqa: E402
from bench.report import duration  # noqa: E402
from bench.runner import frame_stats  # noqa: E402
from paperpbd import metrics  # noqa: E402
from paperpbd.constraints.isometric import isometric_bending  # noqa: E402
from paperpbd.material import PRESETS  # noqa: E402
from paperpbd.simulator import Simulator  # noqa: E402


def _blob() -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, 40, endpoint=False)
    r = 1.0 + 0.25 * np.sin(3 * t) + 0.1 * np.cos(7 * t)
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


def _ring() -> np.ndarray:
    a = np.linspace(0.0, 0.8 * np.pi, 30)
    return np.vstack([np.column_stack([np.cos(a), np.sin(a)]),
                      np.column_stack([0.7 * np.cos(a[::-1]), 0.7 * np.sin(a[::-1])])])


#: outlines: a wobbly blob, a thin ring sector, a cross, a rectangle with a slit
SHAPES = {
    "blob": _blob(),
    "ring": _ring(),
    "cross": np.array([[-1, -.2], [-.2, -.2], [-.2, -1], [.2, -1], [.2, -.2], [1, -.2],
                       [1, .2], [.2, .2], [.2, 1], [-.2, 1], [-.2, .2], [-1, .2]], float),
    "slit": np.array([[0, 0], [2, 0], [2, 1], [1.05, 1], [1.05, 0.3], [0.95, 0.3],
                      [0.95, 1], [0, 1]], float),
}
SEEDS = (0, 1)
VERTICES = 5000
TOLERANCE = 1e-6


class Session:
    """One session's frames on ``sim``: ``frame(targets)`` sets each grabbed vertex's
    target (a dict vertex -> (3,)), steps, and records the frame's time, strain and
    grab miss (the largest distance of a grabbed vertex from its target, over the
    sheet's size), and the largest angle between neighbouring faces (a fold or crumple
    where paper bends smoothly)."""

    def __init__(self, sim: Simulator):
        self.sim = sim
        self.times: list[float] = []
        self.strains: list[float] = []
        self.misses: list[float] = []
        self.angles: list[float] = []  # the largest angle between faces after each frame

    def frame(self, targets: dict[int, np.ndarray]) -> None:
        for v, t in targets.items():
            self.sim.set_target(v, t)
        t0 = time.perf_counter()
        self.sim.step()
        self.times.append(time.perf_counter() - t0)
        self.strains.append(self.sim.max_strain())
        x = self.sim.positions
        self.angles.append(float(np.degrees(np.nanmax(metrics.dihedral_angles(self.sim.sheet,
                                                                             x)))))
        self.misses.append(metrics.grab_residual(x, np.fromiter(targets, np.int64),
                                                 np.array(list(targets.values())))
                           / self.sim.sheet.size)


def _up(length: float) -> np.ndarray:
    return np.array([0.0, 0.0, length])


def one_lift(s: Session, x0: np.ndarray, v: np.ndarray) -> None:
    """One vertex grabbed and lifted by half the sheet's size in 40 frames."""
    a = int(v[0])
    s.sim.grab([a])
    for f in range(1, 41):
        s.frame({a: x0[a] + _up(0.5 * s.sim.sheet.size * f / 40)})


def two_lift(s: Session, x0: np.ndarray, v: np.ndarray) -> None:
    """Two grabbed; the second carried 40% of the way to the first and lifted by a
    fifth of their distance, in 60 frames."""
    a, b = int(v[0]), int(v[1])
    s.sim.grab([a, b])
    d = float(np.linalg.norm(x0[a] - x0[b]))
    for f in range(1, 61):
        s.frame({a: x0[a], b: x0[b] + 0.4 * f / 60 * (x0[a] - x0[b]) + _up(0.2 * d * f / 60)})


def three_pinch(s: Session, x0: np.ndarray, v: np.ndarray) -> None:
    """Three grabbed, pinched 40% of the way to their centroid in 60 frames, the third
    lifted by 0.15 of their closest pair's distance."""
    a, b, c = (int(k) for k in v[:3])
    s.sim.grab([a, b, c])
    m = (x0[a] + x0[b] + x0[c]) / 3.0
    d = min(float(np.linalg.norm(x0[p] - x0[q])) for p, q in ((a, b), (a, c), (b, c)))
    for f in range(1, 61):
        s.frame({k: x0[k] + 0.4 * f / 60 * (m - x0[k]) + _up(0.15 * d * f / 60 if k == c else 0.0)
                 for k in (a, b, c)})


def regrab(s: Session, x0: np.ndarray, v: np.ndarray) -> None:
    """``two_lift``'s carry over 30 frames (30% of the way, a fifth of the distance up),
    then the first let go, a third vertex grabbed where it is, and carried 30% of the
    way to the second (still held) and up by a tenth of their distance in 30 frames."""
    a, b, c = (int(k) for k in v[:3])
    s.sim.grab([a, b])
    d = float(np.linalg.norm(x0[a] - x0[b]))
    for f in range(1, 31):
        s.frame({a: x0[a], b: x0[b] + 0.3 * f / 30 * (x0[a] - x0[b]) + _up(0.2 * d * f / 30)})
    s.sim.release([a])
    s.sim.grab([c])
    xb, xc = s.sim.control.target_of(b).copy(), s.sim.positions[c].copy()
    d = float(np.linalg.norm(xb - xc))
    for f in range(1, 31):
        s.frame({b: xb, c: xc + 0.3 * f / 30 * (xb - xc) + _up(0.1 * d * f / 30)})


def jump(s: Session, x0: np.ndarray, v: np.ndarray) -> None:
    """Two grabbed; the second's target set in one go 40% of the way to the first and
    up by 0.3 of their distance, then five frames."""
    a, b = int(v[0]), int(v[1])
    s.sim.grab([a, b])
    d = float(np.linalg.norm(x0[a] - x0[b]))
    t = x0[b] + 0.4 * (x0[a] - x0[b]) + _up(0.3 * d)
    for _ in range(5):
        s.frame({a: x0[a], b: t})


SCENARIOS: dict[str, Callable[[Session, np.ndarray, np.ndarray], None]] = {
    "one-lift": one_lift, "two-lift": two_lift, "three-pinch": three_pinch,
    "regrab": regrab, "jump": jump}


def run(shape: str, scenario: str, seed: int, vertices: int = VERTICES,
        isometric: float | None = None) -> dict:
    """One session and its solve; the grabbed vertices are drawn by ``seed``.
    ``isometric``: the shape is that many metres across (its bounding box's diagonal)
    of ISOMETRIC_PAPER, bent by the isometric energy instead of the bend links."""
    sheet = piece_from([SHAPES[shape]], [], vertices, f"bench session {shape}")
    if isometric is None:
        sim = Simulator(sheet)
    else:
        weight = PRESETS[ISOMETRIC_PAPER].isometric_stiffness(isometric / sheet.size, sheet)
        sim = Simulator(sheet, bend_stiffness=0.0,
                        constraints=(isometric_bending(sheet, weight),))
    rng = np.random.default_rng(seed)
    grabs = [int(v) for v in rng.choice(sheet.n_vertices, 2, replace=False)]
    while len(grabs) < 3:  # the third drawn on its own (how the sessions were first run)
        v = int(rng.choice(sheet.n_vertices))
        grabs += [] if v in grabs else [v]
    s = Session(sim)
    SCENARIOS[scenario](s, sheet.flat_positions(), np.array(grabs))
    t0 = time.perf_counter()
    iterations = sim.solve(TOLERANCE)
    solve_s = time.perf_counter() - t0
    # the drags' figures (a frame over 1e-3 or off a grab counts as over)
    return {"shape": shape, "scenario": scenario, "seed": seed,
            "n_vertices": sheet.n_vertices, **frame_stats(s.times, s.strains, s.misses),
            "all_s": float(sum(s.times)), "frames": len(s.times),
            "worst_angle_deg": float(max(s.angles)), "solve_iterations": int(iterations),
            "solve_s": solve_s, "solved_strain": sim.max_strain()}


def table(rows: list[dict]) -> str:
    ms = duration

    lines = ["| shape | scenario | seed (vertices) | frame p50 / max | all frames "
             "| worst max strain, frames over | worst angle between faces "
             "| solve(1e-6): iterations, time, max strain |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['shape']} | {r['scenario']} | {r['seed']} ({r['n_vertices']}) "
            f"| {ms(r['median_frame_s'])} / {ms(r['max_frame_s'])} | {ms(r['all_s'])} "
            f"| {r['max_strain']:.1e}, {r['frames_over']} of {r['frames']} "
            f"| {r['worst_angle_deg']:.0f} deg "
            f"| {r['solve_iterations']}, {ms(r['solve_s'])}, {r['solved_strain']:.2e} |")
    return "\n".join(lines)


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=int, default=VERTICES)
    ap.add_argument("--shapes", default=",".join(SHAPES))
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--seeds", default=",".join(str(s) for s in SEEDS))
    ap.add_argument("--isometric", type=float, default=None, metavar="METRES",
                    help=f"each shape that many metres across, of {ISOMETRIC_PAPER} bent by "
                         "the isometric energy (default: the paper's bend links)")
    a = ap.parse_args(argv)
    run("blob", "jump", 0, 1500, a.isometric)  # kernels compiled, caches warm
    rows = [run(shape, scenario, int(seed), a.vertices, a.isometric)
            for shape in a.shapes.split(",") for scenario in a.scenarios.split(",")
            for seed in a.seeds.split(",")]
    text = table(rows)
    print(text)
    return text


if __name__ == "__main__":
    main()

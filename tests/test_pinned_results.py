"""No solver change moves a result unnoticed: final positions of a few bundled scenes, one
per solver path (newton, hybrid's Gauss-Newton and PD phases, gs), equal those stored in
tests/data/pinned_positions.npz.

The pins were first made before the constraints-as-data refactor (commit 24d93e6) and
matched it to the bit on that machine; on an AMD EPYC the same code differed by up to
6e-8 of the sheet size (another CPU's rounding, carried through hundreds of iterations),
and a different factorisation (CHOLMOD, then solvers/cholesky.py, for SuperLU) moved the
hybrid strip drag by 5e-5 (a different rounding of the same Gauss-Newton steps, each
frame solved to its tolerance, not to the bit). So the bound is 1e-4 of the size:
rounding and factorisation backends pass, a changed method does not (the point-grab
weights moved these scenes by 4e-2). A change meant to move a result re-pins with
``python tests/test_pinned_results.py`` and says so in its commit (last: PD's
Anderson mixing in the metric of its matrix in frames (solvers/kernels.py
``anderson_mix``), which moved hybrid_pd_1500, ten iterations a frame, by 1.4e-3 of the
size, strain 1.79e-3 -> 1.98e-3, energy 1.98 -> 1.60, max dihedral 17.0 -> 16.5
degrees; before it a solve's tail picking by strain (newton.TAIL_NEAR), which moved
fig11_compress by 2.4e-3 of the size to a state as converged, 127 -> 113 iterations,
strain 9.86e-7 -> 5.3e-7, energy 3.53e-3 -> 3.62e-3 (its solve stops sooner: the
tolerance is on strain), max dihedral 160.8 degrees both, and the hybrid strip drag by
3.7e-5 (strain 9.88e-7 -> 9.93e-7, energy 4.07e-8 -> 4.18e-8); before it a solve's
Gauss-Newton matrix without the bend links' couplings (solvers/newton.py), which moved
the two scenes that end with a solve by 4.6e-4 and 3.7e-4 of the size to states as
converged: fig11_compress strain 9.90e-7 -> 9.86e-7, energy 3.54e-3 -> 3.53e-3, max
dihedral 160.9 -> 160.8 degrees, and the hybrid strip drag strain 4.9e-7 -> 9.9e-7,
energy 3.5e-8 -> 4.1e-8, max dihedral 8.7 -> 8.7 degrees; before it PD's steps
solving for the force on a factor in single precision (solvers/pd.py, factor.py): the
chaotic hybrid strip drag to a state as converged, strain 9.2e-7 -> 4.9e-7, energy
4.0e-8 -> 3.5e-8, max dihedral 10.9 -> 8.7 degrees, and hybrid_pd_1500 within its pin
(strain 2.02e-3 -> 1.79e-3, energy 2.08 -> 1.98); before it PD's short
edges at power 1.5 (pd.PD_SHORT_LENGTH_POWER): hybrid_pd_1500's strain 2.20e-3 ->
2.02e-3, worst frame 6.3e-3 -> 6.4e-3, energy 4.04 -> 2.08, max dihedral 19 -> 17
degrees, and the chaotic hybrid strip drag to a state as converged, strain 2.3e-7 ->
9.2e-7, energy 3.2e-8 -> 4.0e-8, max dihedral 8.5 -> 10.9 degrees; before it PD's
back-substitution summing each coordinate's backward sweep in two alternating parts,
the same solve to rounding: it moved the chaotic hybrid strip drag by 2.9e-2 of the
size, to a state as converged, strain 9.6e-7 -> 2.3e-7, energy 6.5e-8 -> 3.2e-8, max
dihedral 9.1 -> 8.5 degrees; before it PD's edges
shorter than the mean weighted as springs of one material, pd.PD_SHORT_LENGTH_POWER:
hybrid_pd_1500's strain 2.43e-3 -> 2.20e-3, worst frame 6.8e-3 -> 6.3e-3, energy 3.11 ->
4.04, max dihedral 20 -> 19 degrees, and the chaotic hybrid strip drag to a state as
converged, strain 9.3e-7 -> 9.6e-7, energy 5.7e-8 -> 6.5e-8, max dihedral 10.5 -> 9.1
degrees; before it PD's prediction
at a steady drag computed without trigonometry, the same continued rotation to 1e-16: its
rounding moved the chaotic hybrid strip drag by 2.8e-2 of the size, to a state as
converged, energy 4.1e-8 -> 5.7e-8, strain 8.0e-7 -> 9.3e-7, max dihedral 8 -> 11
degrees; before it the Euler arch a
flat sheet starts from when its grabs are pulled together (Simulator ``buckle``; the
fig11 scenes keep the bump, the paper's baseline), which took the hybrid strip drag's
energy 1.86e-6 -> 4.1e-8 (max dihedral 37 -> 8 degrees), the newton free drag's 11.0 ->
0.11 (final strain 1.9e-2 -> 2.3e-3, worst frame 7.0e-2 -> 4.1e-2) and hybrid_pd_1500's
4.36 -> 3.11 (strain 4.4e-3 -> 2.4e-3, worst frame 0.18 -> 6.8e-3); before it PD's back-
substitution on L and D alone, U = D L^T, the same solve to 2e-15: its rounding moved
the chaotic hybrid strip drag by 1.3e-2 of the size, to a state as converged, energy
1.58e-6 -> 1.86e-6, strain 8.1e-7 -> 4.8e-7, max dihedral 38 -> 37 degrees; before it
newton's Laplacian damping metric, which took fig11_compress's worst frame 2.3e-3 ->
1.3e-3 and energy 9.6e-3 -> 3.5e-3, the hybrid strip drag's energy 4.6e-4 -> 1.6e-6 (max
dihedral 157 -> 38 degrees), and the newton free drag, two iterations a frame, from a
fold of 173 degrees to 32 with its final strain 1.8e-3 -> 1.9e-2; before it PD's edge
weights by rest length, power 0.5, which took the PD-phase scene hybrid_pd_1500 from
strain 5.8e-3 to 4.4e-3 and the hybrid strip drag to another converged buckle, energy
2.4e-4 -> 4.6e-4 (at power 1: 4.1e-3 and 4.0e-4); before it newton's geometric stiffness
at high damping, which moved fig11_compress to another buckle, worst frame 1.7e-2 ->
2.3e-3 and energy 8.4e-3 -> 9.6e-3, and the newton free drag's final strain 1.61e-3 ->
1.77e-3, and the hybrid strip drag to another minimum, energy 4.3e-4 -> 2.4e-4, with the
scatter of the link kernels shared (its rounding); before it the geodesic correction of
rejected steps, which moved three scenes to states of lower energy). The buckling scenes
are chaotic: 1e-12 added to the start moves fig11_compress (as hybrid) by 0.33 and the
hybrid strip drag by 3e-2 of the size, so these pins hold a result to the rounding of
one machine and its libraries.

The newton strip drag is not pinned: its Levenberg-Marquardt accept/reject decisions
flip on rounding, and two CPUs ended 1.6e-2 of the size apart with equally converged
frames."""

from pathlib import Path

import numpy as np
import pytest

from paperpbd.scene import load_scene, parse_scene, run_scene

ROOT = Path(__file__).resolve().parents[1]

PINNED = {
    "fig11_compress": ("assets/scenes/fig11_compress.json", None),
    "strip_free_drag": ("assets/scenes/strip_free_drag.json", None),
    "strip_drag__hybrid": ("assets/scenes/strip_drag.json", "hybrid"),
    "fig11_shear__gs": ("assets/scenes/fig11_shear.json", "gs"),
    # 1525 vertices: above GN_MAX_VERTICES, so hybrid runs PD steps and its prediction
    "hybrid_pd_1500": ({"pattern": {"generator": "rectangle", "width": 2.0, "height": 0.5,
                                    "nx": 60, "ny": 24},
                        "solver": {"method": "hybrid", "iterations": 10},
                        "steps": [{"grab": [{"near": [0, 0.25]}, {"near": [2, 0.25]}]},
                                  {"drag": {"vertex": {"near": [2, 0.25]}, "to": [1.2, 0.25, 0.5],
                                            "frames": 6}},
                                  {"solve": {"tolerance": 1e-4, "max_iterations": 60}}]}, None),
}


@pytest.mark.parametrize("key", sorted(PINNED))
def test_scene_gives_the_pinned_result(key):
    reference = np.load(ROOT / "tests" / "data" / "pinned_positions.npz")[key]
    assert np.abs(_run(key) - reference).max() <= 1e-4 * scene_size(key)


def _scene(key: str):
    source, method = PINNED[key]
    scene = load_scene(ROOT / source) if isinstance(source, str) else parse_scene(source)
    if method is not None:
        scene.method = method
    return scene


def scene_size(key: str) -> float:
    return _scene(key).pattern.size


def _run(key: str) -> np.ndarray:
    return run_scene(_scene(key)).sim.positions


if __name__ == "__main__":  # re-pin
    np.savez_compressed(ROOT / "tests" / "data" / "pinned_positions.npz",
                        **{key: _run(key) for key in PINNED})

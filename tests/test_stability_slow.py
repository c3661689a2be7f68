"""Heavier hard cases (issue 6), run with `python -m pytest -m slow` (the benchmark's
companion; excluded from the default suite)."""

import numpy as np
import pytest

import paperpbd as pp
from tests.conftest import ends

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def sheet10k():
    return pp.SheetModel(pp.patterns.rectangle(1.0, 0.25, 199, 49))


def test_10k_jerk_and_taut_pull(sheet10k):
    sim = pp.Simulator(sheet10k, method="newton")
    a, b = ends(sheet10k.pattern)
    sim.grab([b])
    sim.set_target(b, [11.0, 0.125, 3.0])
    sim.step()
    assert np.isfinite(sim.positions).all() and sim.max_strain() < 1e-3
    sim.grab([a])
    sim.set_target(a, sim.positions[a] + [-1.0, 0, 0])  # 2x the sheet's length apart
    sim.step()
    assert np.isfinite(sim.positions).all() and sim.max_strain() < 1e-3
    assert len(sim.infeasible_grabs()) == 2


def test_10k_drag_then_release_recovers(sheet10k):
    """With the method users get: auto (hybrid at 10k vertices).  Until PD handed its
    stalls over to Gauss-Newton on a patch about the strained edges, the released strip
    stayed at 4.3e-3 for 40 frames (measured 2026-12-15); now 7e-4 at the second frame."""
    sim = pp.Simulator(sheet10k, method="auto")
    assert sim.method == "hybrid"
    a, b = ends(sheet10k.pattern)
    sim.grab([a, b])
    sim.drag(b, [0.6, 0.125, 0.3], 30)
    assert np.isfinite(sim.positions).all()
    sim.release()
    for _ in range(5):  # the interactive target 1e-3 within 5 frames of letting go
        if sim.max_strain() < 1e-3:
            break
        sim.step()
    assert sim.max_strain() < 1e-3


def test_long_drag_on_the_strip():
    sheet = pp.SheetModel(pp.patterns.rectangle(1, 0.25, 40, 10))
    sim = pp.Simulator(sheet, method="newton")
    a, b = ends(sheet.pattern)
    sim.grab([a, b])
    sim.drag(b, [0.55, 0.125, 0.35], 10_000)
    assert sim.frames == 10_000 and sim.max_strain() < 1e-3

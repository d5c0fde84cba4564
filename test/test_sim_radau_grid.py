"""Issue 9's accuracy grid: the fast simulator against scipy Radau on the same equations, over the
thesis' whole sigma1 range (see hydraulic_ros/sim/radau_grid.py for the cases and the rule).

Besides the rule (< 1 um, the target) each case is held to the README's measured worst figures
(Design choices; ``python -m hydraulic_ros.sim.radau_grid --references test/radau_reference``
prints them): open loop 3.3e-7 m (sigma1 8e5, 3 V), closed loop 2.2e-8 m (8e5), the sensitive run
(1.64e3, 3 V) 0.14 um from the converged solve. The grid is deterministic (no noise, no seeds):
the tolerance is the printed figure's rounding (half a unit of its last digit). Measured
2026-12-21: 3.29e-7, 2.16e-8, 1.39e-7 m; Radau at rtol 1e-8 vs 1e-10 on the sensitive run 8.67 um,
rtol 1e-10 vs the converged solve 13.4 um.
"""
import os

import numpy as np
import pytest

from hydraulic_ros.sim import radau_grid as rg

REFERENCES = os.path.join(os.path.dirname(__file__), "radau_reference")
OPEN_LOOP_WORST_M = 3.35e-7  # README: 3.3e-7 m
CLOSED_LOOP_WORST_M = 2.25e-8  # README: 2.2e-8 m
SENSITIVE_VS_CONVERGED_M = 0.145e-6  # README: 0.14 um


@pytest.mark.parametrize("u", rg.OPEN_LOOP_COMMANDS)
@pytest.mark.parametrize("sigma1", rg.GRID_SIGMA1)
def test_open_loop_matches_radau(sigma1, u):
    d = rg.open_loop_case(sigma1, u)
    assert d["passes"], d
    if d["sensitive"]:
        assert (sigma1, u) == (1.64e3, 3.0), d  # the one run sensitive to breakaway timing
        assert d["fast_vs_tight_m"] < SENSITIVE_VS_CONVERGED_M, d
    else:
        assert d["fast_vs_r10_m"] < OPEN_LOOP_WORST_M, d


@pytest.mark.parametrize("sigma1", rg.GRID_SIGMA1)
def test_closed_loop_matches_radau(sigma1):
    d = rg.closed_loop_case(REFERENCES, sigma1)
    assert d["key_matches"], "reference made with other parameters or gains: regenerate (radau_grid --write)"
    assert d["passes"], d
    assert not d["sensitive"] and d["fast_vs_r10_m"] < CLOSED_LOOP_WORST_M, d


@pytest.mark.parametrize("sigma1", rg.GRID_SIGMA1)
def test_closed_loop_references_are_current(sigma1):
    """Stale references fail: Radau re-run live over the first 0.25 s reproduces the stored
    positions (same code path and tolerance, so to the storage quantum)."""
    ref = rg.load_closed_loop_reference(REFERENCES, sigma1)
    _, y, _ = rg.closed_loop_reference(sigma1, duration=rg.SPOT_CHECK_S)
    n = y.shape[0]
    assert np.max(np.abs(y[:, 2] - ref["x_r10"][:n])) < 1e-10
    assert np.ptp(y[:, 2]) > 2e-5  # the span moves the piston (the step is under way; pre-sliding at 8e5)

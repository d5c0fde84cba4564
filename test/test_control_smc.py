"""Sliding-mode controller: gains validation and the thesis' closed-loop results."""
import math

import numpy as np
import pytest

from hydraulic_ros.control.references import Sine, Step, evaluate
from hydraulic_ros.control.sliding_mode import GainError, SlidingModeGains
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.sim import thesis_runs as tr


@pytest.mark.parametrize("kw,fragment", [
    (dict(eps=0.0), "eps"), (dict(eps=-1.0), "eps"), (dict(lambda1=0.0), "unstable"),
    (dict(lambda2=-3.0), "unstable"), (dict(switching_law="foo"), "unknown"), (dict(eta=float("nan")), "finite"),
])
def test_invalid_gains_refused(kw, fragment):
    with pytest.raises(GainError, match=fragment):
        SlidingModeGains(**kw).validate()


def test_reference_derivatives_are_consistent():
    for ref in (Step(0.05, 0.02, 0.1, 0.05), Sine(0.02, 0.5, math.pi / 4, 0.05)):
        t = np.linspace(0.15, 2.0, 2001)
        d = evaluate(ref, t)
        dt = t[1] - t[0]
        for k in range(3):
            num = np.gradient(d[:, k], dt)
            assert np.allclose(num[5:-5], d[5:-5, k + 1], atol=1e-3 * max(1.0, np.abs(d[:, k + 1]).max()))
    assert evaluate(Step(0.05, 0.02, 0.0, 0.05), [10.0])[0, 0] == pytest.approx(0.07, abs=1e-9)


@pytest.fixture(scope="module")
def params():
    return load_parameters()


# The demo's figures (docs/results/demo.md; ``hydraulic-demo --json``) are noise-free and
# deterministic: ``hydraulic-bench demo-sweep --json`` gives the same step, chattering and thesis-eps
# figures to every printed digit with the integrator's tolerances 3x and 10x tighter, so each is
# asserted at its printed precision (half a unit of the last printed digit). The sine is
# stick-slip: it moves with the integrator's tolerances (RMS 0.733-0.741 mm, max 4.00-4.09 mm at
# x1, x0.3, x0.1), so its tolerance is that numerical spread, rounded outward. With sensor noise
# (seeds 1-10, docs/results/accuracy.md) the step settles in 1.133-1.166 s and the sine's RMS is
# 0.54-0.74 mm: the README's figures are the noise-free run's.
def _printed(value, text: str, scale: float = 1.0) -> bool:
    """``value`` (SI) times ``scale`` rounds to ``text``: within half a unit of its last digit."""
    mantissa = text.lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(text.lower().split("e")[1]) if "e" in text.lower() else 0
    return abs(value * scale - float(text)) <= 0.5 * 10.0 ** (exponent - decimals) * (1 + 1e-9)


def test_step_at_the_readme_figures(params):
    """20 mm step, eps 1.0: 2 % settling 1.13 s, overshoot 1.7 %, steady-state error 0.005 mm (thesis:
    about 1 s, no steady-state error)."""
    _, m = tr.run_step(params, tr.STEP_GAINS_1KHZ)
    assert _printed(m["settling_time_s"], "1.13"), m
    assert _printed(m["overshoot_pct"], "1.7"), m
    assert _printed(m["steady_state_error_m"], "0.005", 1e3), m


def test_sine_at_the_readme_figures(params):
    """20 mm, 0.5 rad/s sine, eta 5e4, eps 5.0, after 1 s: RMS 0.74 mm, max 4.1 mm (module note)."""
    _, m = tr.run_sine(params, tr.SINE_GAINS_1KHZ)
    assert 0.725e-3 <= m["rms_error_m"] <= 0.75e-3, m
    assert 3.95e-3 <= m["max_error_m"] <= 4.15e-3, m


def test_boundary_layer_cuts_chattering_38x(params):
    """TV(u) of the sgn law 784 V/s against the sat law's 20.5 V/s: 38x less (the boundary layer's
    job: >= 10x); with the thesis' eps 0.1 at 1 kHz the step settles in 1.21 s but the layer cuts
    chattering only 4.9x (the numerics note of docs/design/plant_model.md)."""
    c = tr.chattering(params, tr.STEP_GAINS_1KHZ)
    assert _printed(c["tv_sgn_per_s"], "784") and _printed(c["tv_sat_per_s"], "20.5"), c
    assert _printed(c["ratio"], "38"), c
    t = tr.chattering(params, tr.THESIS_STEP_GAINS)
    assert _printed(t["ratio"], "4.9"), t
    _, m = tr.run_step(params, tr.THESIS_STEP_GAINS)
    assert _printed(m["settling_time_s"], "1.21"), m


@pytest.fixture(scope="module")
def robustness_cases(params):
    return tr.robustness(params, tr.STEP_GAINS_1KHZ)


def test_robustness_passive_reachable_cases_meet(robustness_cases):
    """Where the target is reachable and the friction model is passive (sigma1 100, 300 are inside
    alpha2 alpha0/alpha1 = 445 N s/m), the SMC's steady-state error is < 0.1 mm and its RMS error
    below the P baseline's; there the friction never released energy."""
    passive = [c for c in robustness_cases if c.passive]
    assert {c.sigma1 for c in passive} == {100.0, 300.0}
    for c in passive:
        assert c.reachable and not c.friction_released_energy
        for law in (c.smc, c.smc_eps05):
            assert law.steady_state_error_m < 1e-4 and law.rms_error_m < c.p.rms_error_m, c


def test_robustness_reasons_are_computed(robustness_cases):
    """Full command reaches the target (sigma1 1e5 in ~1 s, 8e5 in 2.3-3.1 s: issue 9's Radau/RK4
    figures); at 8e5 the friction releases > 1e4 J; every miss names one of the computed facts."""
    by = {(c.sigma1, c.stiction_scale): c for c in robustness_cases}
    assert 0.9 < by[(1e5, 0.75)].reach_time_s < 1.2 and 0.9 < by[(1e5, 1.25)].reach_time_s < 1.2
    assert 2.0 < by[(8e5, 0.75)].reach_time_s < 2.6 and 2.8 < by[(8e5, 1.25)].reach_time_s < 3.4
    assert by[(8e5, 0.75)].friction_released_energy_j > 1e4 and by[(8e5, 1.25)].friction_released_energy_j > 1e4
    for c in robustness_cases:
        for law in (c.smc, c.smc_eps05):
            if law.meets:
                assert law.why == ""
            elif law.released:
                assert law.why.startswith("energy-releasing friction") and f"{law.released_energy_j:.3g} J" in law.why
            elif not c.reachable:
                assert law.why.startswith("unreachable")
            else:
                assert law.why.startswith("controller limitation")
    # the only miss without released energy: sigma1 1e5 with stiction x1.25 (pre-sliding creep), which
    # the halved boundary layer settles
    no_release_misses = [k for k, c in by.items() if not c.smc.meets and not c.smc.released]
    assert no_release_misses == [(1e5, 1.25)]
    assert by[(1e5, 1.25)].smc_eps05.steady_state_error_m < 1e-4 < by[(1e5, 1.25)].smc.steady_state_error_m


# README's robustness table (sigma1 N s/m, stiction scale): reach s, released J, then steady-state
# error / RMS error in mm of the SMC (eps 1.0), the SMC with eps 0.5 and P, as printed. Every cell
# but one is the same to the printed digit at the integrator's tolerances x1, x0.3, x0.1
# (``hydraulic-bench demo-sweep``); P at sigma1 8e5, stiction x1.25 (energy-releasing, the piston
# flung to a stroke end) moves with them: 74.9-79.0 / 51.0-55.1 mm (README said 77.5 / 53.1).
ROBUSTNESS_TABLE = {
    (100.0, 0.75): ("0.96", "0", "0.000", "4.28", "0.000", "4.28", "0.000", "4.41"),
    (100.0, 1.25): ("1.02", "0", "0.000", "4.45", "0.000", "4.45", "0.000", "4.59"),
    (300.0, 0.75): ("0.96", "0", "0.000", "4.28", "0.000", "4.28", "0.000", "4.42"),
    (300.0, 1.25): ("1.02", "0", "0.000", "4.45", "0.000", "4.45", "0.000", "4.59"),
    (1.64e3, 0.75): ("0.96", "0", "0.000", "4.31", "0.000", "4.31", "0.000", "4.44"),
    (1.64e3, 1.25): ("1.02", "0", "0.000", "4.49", "0.000", "4.49", "0.000", "4.62"),
    (1e4, 0.75): ("0.96", "0", "0.0001", "4.44", "0.000", "4.44", "0.000", "4.54"),
    (1e4, 1.25): ("1.02", "0", "0.0001", "4.68", "0.000", "4.68", "0.000", "4.78"),
    (1e5, 0.75): ("0.99", "8.1e3", "6.61", "13.26", "0.122", "8.71", "5.64", "20.02"),
    (1e5, 1.25): ("1.08", "0", "0.173", "6.25", "0.038", "6.28", "0.078", "6.27"),
    (8e5, 0.75): ("2.27", "2.4e5", "83.7", "72.4", "83.7", "72.4", "82.7", "73.2"),
    (8e5, 1.25): ("3.11", "5.3e5", "90.1", "72.1", "90.1", "72.1", None, None),
}
SMC_RELEASED_J = {(1e5, 0.75): "3.9e3", (8e5, 0.75): "2.4e5", (8e5, 1.25): "5.3e5"}  # the SMC run's own


def test_robustness_table_at_the_readme_figures(robustness_cases):
    by = {(c.sigma1, c.stiction_scale): c for c in robustness_cases}
    assert set(by) == set(ROBUSTNESS_TABLE)
    for key, row in ROBUSTNESS_TABLE.items():
        c = by[key]
        reach, released, *mm = row
        assert _printed(c.reach_time_s, reach), (key, c.reach_time_s)
        if released == "0":
            assert not c.friction_released_energy, (key, c.friction_released_energy_j)
        else:
            assert _printed(c.friction_released_energy_j, released), (key, c.friction_released_energy_j)
        got = (c.smc.steady_state_error_m, c.smc.rms_error_m, c.smc_eps05.steady_state_error_m,
               c.smc_eps05.rms_error_m, c.p.steady_state_error_m, c.p.rms_error_m)
        for want, value in zip(mm, got):
            assert want is None or _printed(value, want, 1e3), (key, want, value * 1e3)
    p = by[(8e5, 1.25)].p
    assert 74.8 <= p.steady_state_error_m * 1e3 <= 79.1 and 50.9 <= p.rms_error_m * 1e3 <= 55.2, p
    for key, want in SMC_RELEASED_J.items():
        assert _printed(by[key].smc.released_energy_j, want), (key, by[key].smc.released_energy_j)


def test_estimate_catch_up_equals_waiting(params):
    """smc_controller's estimate_sync catchup: restoring a published estimate and stepping
    over the following samples gives the estimator's own result for the newest sample, bit for
    bit (so the lockstep graph's run does not depend on how old the estimate it caught up from was)."""
    from hydraulic_ros.control.runtime import FrictionEstimatorCore

    r, _ = tr.run_step(params, tr.STEP_GAINS_1KHZ, 1.2)
    samples = list(zip(r["x_p"], r["p1"], r["p2"]))
    ref = FrictionEstimatorCore(params)
    published = [ref.update(*s) for s in samples]
    other = FrictionEstimatorCore(params)
    for k in (50, 700, 1000, 1150):  # at rest, accelerating, arriving, settling
        for lag in (1, 3):
            other.restore(published[k - lag], *samples[k - lag])
            for j in range(k - lag + 1, k + 1):
                got = other.update(*samples[j])
            want = published[k]
            assert got == want, (k, lag, got, want)

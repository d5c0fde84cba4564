"""The controller's model compensations (issue 13), in process: each hidden effect worsens the thesis
sine, and the same effect in the controller's model brings the tracking back.

The plant here has passive friction (sigma1 300 N s/m, inside the LuGre bound alpha2 alpha0/alpha1 =
445): on the thesis' sigma1 1e4 the sine error is the stick-slip limit cycle (~1 mm whatever the
model; docs/results/diagnosis.md, Closing the loop) and would hide what a compensation does. Payload is not here:
docs/results/diagnosis.md, Closing the loop.

Tolerances from the noise seeds 1-20 (``hydraulic-bench compensation-sweep --seeds 20 --json``,
docs/results/accuracy.md; clean, before and after runs of one seed share its noise): each figure's
three-sigma bound over the seeds (mean -+ 3 sd), rounded outward; the worst seed in brackets.
Clean plant 0.0126-0.0163 mm (bound 0.018 mm). Before, per effect, two-sided (the README's
figures are these means). Drop of the sine RMS, per effect: null bias >= 76 % (78.2 %, seed 6),
deadband 86 % (87.8 %, 6), spring 93 % (93.4 %, 1), asymmetry 89 % (90.6 %, 20), leak 75 % (77.3 %,
6), direction-dependent friction 89 % (89.4 %, 7): "75-94 %". After over clean: asymmetry <= 3.1x
(2.72x, seed 20), the others <= 1.2x (1.12x, deadband, seed 13). The old claim "within 2x of the
clean plant" held for asymmetry on seed 1 (1.63x) but not on 13 of the 20 seeds. The suite runs
seeds 1-8 (13 runs of 16 s per seed, ~2 s).
"""
import math

import numpy as np
import pytest

from hydraulic_ros.cli.bench_accuracy import COMPENSATION_EFFECTS, THESIS_STEP_EFFECTS, compensation_case
from hydraulic_ros.control.sliding_mode import DEADBAND_SMOOTHING, valve_precompensation
from hydraulic_ros.exceptions import ParameterError
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.model.sensors import PositionLag, SensorArtefacts

BASE = load_parameters().replace(sigma1=300.0)
SEEDS = range(1, 9)
MAX_CLEAN_M = 0.018e-3
# effect: (before [m] (the seeds' mean), its three-sigma relative bound, least drop, most after / clean)
FIGURES = {
    "valve_null_bias": (0.0723e-3, 0.02, 0.76, 1.2),
    "deadband_width": (0.1472e-3, 0.01, 0.86, 1.2),
    "load_spring_stiffness": (0.1775e-3, 0.02, 0.93, 1.2),
    "asymmetry_ratio": (0.4120e-3, 0.005, 0.89, 3.1),
    "leakage_coefficient": (0.0742e-3, 0.04, 0.75, 1.2),
    "friction_direction_ratio": (0.1049e-3, 0.01, 0.89, 1.2),
}


@pytest.mark.parametrize("effect", COMPENSATION_EFFECTS, ids=lambda d: next(iter(d)))
def test_effect_in_the_model_restores_the_tracking(effect):
    before_m, before_rel, min_drop, max_after_over_clean = FIGURES[next(iter(effect))]
    for s in SEEDS:
        r = compensation_case(effect, s)
        assert r["clean_m"] < MAX_CLEAN_M, (s, r)
        assert r["before_m"] == pytest.approx(before_m, rel=before_rel), (s, r)
        assert r["drop"] >= min_drop, (s, r)
        assert r["after_over_clean"] <= max_after_over_clean, (s, r)


# The thesis plant (sigma1 1e4, stick-slip): the sine RMS is the limit cycle's (clean plant 0.88-1.51
# mm over seeds 1-20), which no compensation changes; the step's steady-state error is what a
# compensation shows (docs/results/diagnosis.md, Closing the loop). Three-sigma bounds of seeds 1-20, or the worst
# seed where that lies outside (a skewed spread), rounded outward; worst seed in brackets: clean
# <= 0.023 mm (0.0226, seed 17); null bias before >= 0.077 mm (0.0789, seed 7), after <= 0.025 mm
# (0.0230, seed 1); deadband before >= 0.038 mm (0.0386, seed 8; its three-sigma bound 0.039 is
# above that seed), after <= 0.026 mm (0.0249, seed 4).
THESIS_STEP = {"valve_null_bias": (0.077e-3, 0.025e-3), "deadband_width": (0.038e-3, 0.026e-3)}
THESIS_CLEAN_STEP_M = 0.023e-3


@pytest.mark.parametrize("effect", THESIS_STEP_EFFECTS, ids=lambda d: next(iter(d)))
def test_thesis_plant_step_error_back_to_the_clean_level(effect):
    least_before, most_after = THESIS_STEP[next(iter(effect))]
    for s in SEEDS:
        r = compensation_case(effect, s, sigma1=None)
        assert r["clean_step_sse_m"] <= THESIS_CLEAN_STEP_M, (s, r)
        assert r["before_step_sse_m"] >= least_before and r["after_step_sse_m"] <= most_after, (s, r)


def test_neutral_model_is_the_thesis_law():
    """All extension slots neutral: the command is the uncompensated law's (bias and deadband 0)."""
    P = BASE.to_array()
    for u in (-3.0, -0.01, 0.0, 0.2, 7.5):
        assert valve_precompensation(u, P) == u


def test_deadband_inverse_and_bias():
    P = BASE.replace(deadband_width=0.25, valve_null_bias=0.12).to_array()
    w = 0.25
    assert valve_precompensation(1.0, P) == pytest.approx(1.0 + w + 0.12)
    assert valve_precompensation(-1.0, P) == pytest.approx(-1.0 - w + 0.12)
    # linear through zero inside the smoothing band (no 2w jump that would chatter at u = 0)
    d = DEADBAND_SMOOTHING * w
    assert valve_precompensation(0.5 * d, P) == pytest.approx(0.5 * d + 0.5 * w + 0.12)
    assert valve_precompensation(0.0, P) == pytest.approx(0.12)


def test_sensor_artefacts_round_trip_and_refusals():
    a = SensorArtefacts.from_parameters({"pressure_sensor_offset_p1": -15000.0, "pressure_sensor_gain_p2": 0.96})
    assert a.true_pressure(a.measured_pressure(6.0e5, "p1"), "p1") == pytest.approx(6.0e5, rel=1e-12)
    assert a.measured_pressure(6.0e5, "p2") == pytest.approx(0.96 * 6.0e5)
    assert SensorArtefacts.from_parameters({}).is_neutral()
    with pytest.raises(ParameterError, match="pressure_sensor_gain_p1.*out of range"):
        SensorArtefacts.from_parameters({"pressure_sensor_gain_p1": 0.0})
    with pytest.raises(ParameterError, match="position_sensor_lag_order"):
        SensorArtefacts.from_parameters({"position_sensor_lag": 0.004, "position_sensor_lag_order": 1.5})


@pytest.mark.parametrize("order", [1, 2])
def test_position_lag_step_response(order):
    """A unit step through 1/(tau s + 1)^n sampled at 1 ms: at t = tau the first-order response is
    1 - 1/e, the second-order one 1 - 2/e (exact for the sampled filter within one sample)."""
    tau, dt = 0.004, 1e-3
    lag = PositionLag(tau, order, dt)
    assert lag(0.0) == 0.0  # settled at the first sample
    y = [lag(1.0) for _ in range(int(round(tau / dt)))]
    want = 1 - math.exp(-1) if order == 1 else 1 - 2 * math.exp(-1)
    assert y[-1] == pytest.approx(want, abs=0.06)
    assert np.all(np.diff(y) > 0)
    assert PositionLag(0.0, 1, dt)(0.123) == 0.123  # no lag: the sample itself

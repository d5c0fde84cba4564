"""The controller's compensation of the rig structures the thesis leaves out (issue 18), in process: each
effect in the plant alone against the same effect also in the controller's model (and, for the LVDT
nonlinearity, in the artefacts the controller undoes), over 5 noise seeds.

The plant is the passive one of test_control_compensation (sigma1 300 N s/m): on the thesis' 1e4 the
stick-slip limit cycle (~1 mm) hides what a compensation does. Sizes: the shared recordings s04, s06,
s07 and s03. Metrics: the thesis sine's RMS error after its first second (4 s step, then 12 s sine) and
the step's steady-state error (mean over 3-4 s). What the controller cannot carry (the compliant load,
thermal drift, the hoses' oil volume) is logged as not compensated by the node.
"""
import math

import numpy as np
import pytest

from hydraulic_ros.cli.graph_demo import SINE, default_gains, sine_metrics
from hydraulic_ros.control.references import Sine, Step
from hydraulic_ros.control.runtime import ControllerCore
from hydraulic_ros.control.sample_correction import chamber_pressures_from_ports, correct_sample
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.model.sensors import SensorArtefacts
from hydraulic_ros.sim.closed_loop import SensorModel, simulate_closed_loop

BASE = load_parameters().replace(sigma1=300.0)
START = 0.05
OFFSET = START + 0.02 - SINE["amplitude"] * math.sin(SINE["phase"])
SEEDS = range(1, 6)
NONLINEARITY = SensorArtefacts(position_quadratic=-0.6, position_centre=0.07)


def run(plant, model, seed, artefacts=None, model_artefacts=None, reference=None, duration=16.0):
    return simulate_closed_loop(plant, default_gains(), reference or Sine(offset=OFFSET, t0=4.0, **SINE), duration,
                                initial_position=START, n_sub=2, model_params=model, seed=seed,
                                sensors=SensorModel.typical(artefacts=artefacts or SensorArtefacts()),
                                model_sensors=model_artefacts)


def metrics(r) -> tuple[float, float]:
    """(sine RMS error, step steady-state error) [m] of a run with the thesis step and sine."""
    m = r.t >= 4.0
    k = (r.t > 3.0) & (r.t < 4.0)
    return (sine_metrics(r.t[m], r["x_p_true"][m], r["x_ref"][m])["rms_error_m"],
            abs(float(np.mean(r["x_p_true"][k] - r["x_ref"][k]))))


@pytest.fixture(scope="module")
def clean():
    return np.array([metrics(run(BASE, BASE, s)) for s in SEEDS])


def compare(changes, artefacts=None):
    """(before, after) metrics per seed: the effect in the plant only, and in the model too."""
    plant = BASE.replace(**changes)
    before = np.array([metrics(run(plant, BASE, s, artefacts)) for s in SEEDS])
    after = np.array([metrics(run(plant, plant, s, artefacts, artefacts)) for s in SEEDS])
    return before, after


def test_pressure_dependent_friction_in_the_estimator(clean):
    """s04's seals (alpha0 24 N + 5e-5 N/Pa (p1 + p2)): the Coulomb level on the sample's pressures in the
    estimator's LuGre g. Measured (5 seeds): sine 0.022-0.024 mm -> 0.013-0.015 mm (after / before 0.59-0.66,
    after / clean 0.95-1.03), step error 0.0082-0.0089 -> 0.0075-0.0081 mm (0.91-0.92)."""
    before, after = compare(dict(friction_pressure_coefficient=5e-5, alpha0=24.0))
    assert np.all(after[:, 0] < 0.75 * before[:, 0]), (before, after)
    assert np.all(after[:, 0] < 1.15 * clean[:, 0]), (after, clean)
    assert np.all(after[:, 1] < 0.96 * before[:, 1]), (before, after)


def test_underlap_in_the_valve_model(clean):
    """s06's spool (0.35 V on all edges): the law's valve term with both edges near null. Measured: sine
    0.188-0.196 mm -> 0.013-0.014 mm (after / before 0.066-0.073, after / clean 0.92-0.96); the step error
    is back at the clean run's (after / clean 0.96-1.00; before 0.69-1.5 of it, both signs of drift)."""
    before, after = compare(dict(underlap_width=0.35))
    assert np.all(after[:, 0] < 0.1 * before[:, 0]), (before, after)
    assert np.all(after[:, 0] < 1.1 * clean[:, 0]), (after, clean)
    assert np.all(np.abs(after[:, 1] - clean[:, 1]) < 0.08 * clean[:, 1]), (after, clean)


def test_position_sensor_nonlinearity_undone_on_the_samples(clean):
    """s07's LVDT (x_meas = x - 0.6 1/m (x - 70 mm)^2), undone on every sample: the sine's error falls from
    0.357 mm to the clean run's (after / clean 0.99-1.00), and a step to 90 mm (20 mm from the centre, where
    the reading is 0.24 mm short) settles on the true target."""
    before, after = compare({}, NONLINEARITY)
    assert np.all(before[:, 0] > 20 * clean[:, 0])
    assert np.all(np.abs(after[:, 0] / clean[:, 0] - 1.0) < 0.03), (after, clean)
    step = Step(START, 0.04)
    for seed in SEEDS[:2]:
        b = run(BASE, BASE, seed, NONLINEARITY, None, step, 4.0)
        a = run(BASE, BASE, seed, NONLINEARITY, NONLINEARITY, step, 4.0)
        k = b.t > 3.0
        assert np.mean(b["x_p_true"][k]) - 0.09 == pytest.approx(0.6 * 0.02 ** 2, rel=0.15)
        assert abs(np.mean(a["x_p_true"][k]) - 0.09) < 0.02e-3


def test_hose_correction_estimates_the_chamber_pressures():
    """Behind hoses the controller's chamber pressures are the port pressures less R q at the valve model's
    flow. On the noise-free sine with s03's hoses (R 1.5e9 Pa s/m^3, 6e-6 m^3) the RMS error of p1 falls from
    14.2 kPa (the port reading) to 4.8 kPa (what is left is the hose's filling flow V/beta dp/dt), with a
    1e-6 m^3 hose to 0.12 kPa (p2 alike). Tracking: with the default observer the acceleration is kinematic, so the estimate
    changes neither the sine nor the step (identical to 1e-6 relative); what the hose costs (sine 0.30 mm
    against 0.015 mm clean) is the lag R V/beta = 5 ms of its oil volume, not compensated."""
    for volume, was, now in ((6e-6, 10e3, 6e3), (1e-6, 10e3, 0.3e3)):
        plant = BASE.replace(line_resistance=1.5e9, line_volume=volume)
        r = simulate_closed_loop(plant, default_gains(), Sine(offset=OFFSET, t0=4.0, **SINE), 16.0,
                                 initial_position=START, n_sub=2)
        P = plant.to_array()
        u_prev = np.r_[0.0, r["u"][:-1]]
        est = np.array([chamber_pressures_from_ports(a, b, u, P) for a, b, u in zip(r["p1"], r["p2"], u_prev)])
        m = r.t >= 4.0
        for i, c in enumerate(("p1", "p2")):
            assert np.sqrt(np.mean((r[c] - r[c + "_true"])[m] ** 2)) > was
            assert np.sqrt(np.mean((est[m, i] - r[c + "_true"][m]) ** 2)) < now
    before, after = compare(dict(line_resistance=1.5e9, line_volume=6e-6))
    np.testing.assert_allclose(after, before, rtol=0.02)
    assert np.all(before[:, 0] > 0.15e-3)  # the hose's lag: 10x the clean run's error, left as it is


def test_neutral_correction_passes_the_sample_bit_for_bit():
    P = BASE.to_array()
    sa = SensorArtefacts().to_array()
    out = np.zeros(5)
    for x, p1, p2 in ((0.0731234, 512345.678, 623456.789), (0.01, -3.0, 2e6)):
        correct_sample(x, p1, p2, 3.3, P, sa, out)
        assert tuple(out) == (x, p1, p2, p1, p2)
    core = ControllerCore(BASE, default_gains())
    assert core.correct_sample(0.05, 4e5, 5e5) == (0.05, 4e5, 5e5, 4e5, 5e5)

"""The simulator, its sensor chain and the generator with the rig structures the thesis leaves out
(issue 18): Radau agreement per effect, what the sensors read, the 11-state layout in step-by-step use,
and the generator's recordings against their twins without the effect (the shared recordings'
detectability rule, recordings/README.md)."""
import os

import numpy as np
import pytest
from scipy.ndimage import binary_dilation, uniform_filter1d

from hydraulic_ros.diagnose.generator import SensorChain, _continued, generate
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.model.plant import PP1, effective_bulk_modulus, leak_flow, viscous_coefficient
from hydraulic_ros.model.sensors import TYPICAL_NOISE, SensorArtefacts
from hydraulic_ros.sim import radau_grid as rg
from hydraulic_ros.sim.closed_loop import SensorModel, simulate_batch, simulate_closed_loop
from hydraulic_ros.sim.integrator import PlantSimulator
from hydraulic_ros.sim.thesis_runs import STEP_GAINS_1KHZ, step_reference

REFERENCES = os.path.join(os.path.dirname(__file__), "radau_reference")
BASE = load_parameters()


@pytest.mark.parametrize("effect", rg.STRUCTURAL_CASES)
def test_closed_loop_with_the_effect_matches_radau(effect):
    """3 s of the 1 kHz SMC step with the effect (s03-s08 size) against scipy Radau at rtol 1e-10 on the same
    equations: position RMS < 1 um (measured 0.2 to 35 nm; Radau at 1e-8 agrees with 1e-10 to 1e-11 m, so
    no run is sensitive to breakaway timing)."""
    d = rg.closed_loop_case(REFERENCES, effect)
    assert d["key_matches"], "reference made with other parameters or gains: regenerate (radau_grid --write DIR --structural)"
    assert not d["sensitive"] and d["passes"], d
    assert d["fast_vs_r10_m"] < rg.TARGET_RMS_M


@pytest.mark.parametrize("effect", rg.STRUCTURAL_CASES)
def test_structural_references_are_current(effect):
    """Stale references fail: Radau re-run live over the first 0.25 s reproduces the stored positions."""
    ref = rg.load_closed_loop_reference(REFERENCES, effect)
    _, y, _ = rg.closed_loop_reference(effect, duration=rg.SPOT_CHECK_S)
    n = y.shape[0]
    assert np.max(np.abs(y[:, 2] - ref["x_r10"][:n])) < 1e-10
    assert np.ptp(y[:, 2]) > 2e-5


def test_the_sensors_read_the_ports_and_the_lvdt_nonlinearity():
    """Noise-free closed loop: behind hoses the pressure samples are the port pressures, else the chambers';
    the position samples carry the LVDT nonlinearity."""
    line = simulate_closed_loop(BASE.replace(line_resistance=1.5e9, line_volume=6e-6), STEP_GAINS_1KHZ,
                                step_reference(), 0.5)
    np.testing.assert_array_equal(line["p1"], line["p1_port_true"])
    np.testing.assert_array_equal(line["p2"], line["p2_port_true"])
    assert np.max(np.abs(line["p1_port_true"] - line["p1_true"])) > 5e3
    assert line.state.shape == (500, 11)
    plain = simulate_closed_loop(BASE, STEP_GAINS_1KHZ, step_reference(), 0.5)
    np.testing.assert_array_equal(plain["p1"], plain["p1_true"])
    np.testing.assert_array_equal(plain["p1_port_true"], plain["p1_true"])
    assert plain.state.shape == (500, 7)
    art = SensorArtefacts(position_quadratic=-0.6, position_centre=0.09)
    nl = simulate_closed_loop(BASE, STEP_GAINS_1KHZ, step_reference(), 2.0, sensors=SensorModel(artefacts=art))
    np.testing.assert_array_equal(nl["x_p"], art.measured_position(nl["x_p_true"]))
    assert np.max(np.abs(nl["x_p"] - nl["x_p_true"])) > 0.2e-3


def test_sensor_model_holds_noise_and_one_set_of_artefacts():
    """The runner's sensor model is noise and quantisation plus a SensorArtefacts; artefact fields given to
    ``typical`` (as the in-process close-the-loop cycle passes them) go into it."""
    s = SensorModel.typical(offset_p1=3e3, position_lag=0.01, quant_x_p=1e-6)
    assert s.artefacts == SensorArtefacts(offset_p1=3e3, position_lag=0.01)
    assert (s.noise_x_p, s.noise_p1, s.noise_x_v, s.quant_x_p) == (TYPICAL_NOISE["x_p"], TYPICAL_NOISE["p1"],
                                                                    TYPICAL_NOISE["x_v"], 1e-6)
    assert SensorChain().noise_p == TYPICAL_NOISE["p1"] and SensorChain().noise_x_p == TYPICAL_NOISE["x_p"]


def test_step_by_step_simulator_changes_layout_at_run_time():
    """plant_sim's simulator: a hose switched on at run time adds the port states at the chamber pressures
    (the sensors then read them) and off again drops them; the motion carries on."""
    sim = PlantSimulator(BASE, position=0.05, n_sub=2)
    for _ in range(50):
        sim.step(2.0, 1e-3)
    y7 = sim.state.copy()
    sim.set_parameters(BASE.replace(line_resistance=1.5e9, line_volume=6e-6), u_held=2.0)
    assert sim.state.shape == (11,) and sim.state[PP1] == y7[4]
    assert sim.sensor_pressures() == (y7[4], y7[5])
    for _ in range(50):
        sim.step(2.0, 1e-3)
    assert sim.sensor_pressures()[0] - sim.state[4] > 1e3  # flow into chamber 1: the port leads
    sim.set_parameters(BASE)
    assert sim.state.shape == (7,)
    sim.step(2.0, 1e-3)
    assert sim.state[2] > y7[2] + 2e-5  # it moved on (50 um in 0.1 s at 2 V)


def test_batch_refuses_mixed_layouts():
    with pytest.raises(ValueError, match="mix plant layouts"):
        simulate_batch([BASE, BASE.replace(load_mass=0.2)], STEP_GAINS_1KHZ, step_reference(), 0.01)


def test_generator_segments_carry_the_thermal_drift():
    """The generator restarts the simulator's clock at each segment: the continued plant at t is the
    drifting plant at t0 + t (beta, alpha2, laminar leak)."""
    p = BASE.replace(beta_drift_rate=-0.08 / 30.0, alpha2_drift_rate=-0.01, leakage_drift_rate=1e-12 / 30.0)
    P = p.to_array()
    t0 = 12.0
    Q = _continued(p, t0).to_array()
    for t in (0.0, 3.7, 15.0):
        assert effective_bulk_modulus(5e5, Q, t)[0] == pytest.approx(effective_bulk_modulus(5e5, P, t0 + t)[0], rel=1e-12)
        assert viscous_coefficient(0.01, Q, t) == pytest.approx(viscous_coefficient(0.01, P, t0 + t), rel=1e-12)
        assert leak_flow(6e5, 4e5, Q, t)[0] == pytest.approx(leak_flow(6e5, 4e5, P, t0 + t)[0], rel=1e-12)


# the shared recordings' sizes (structural/ s03-s08) and the channel where each shows by itself
TWIN_CASES = {
    "pressure_line": (dict(line_resistance=1.5e9, line_volume=6e-6), {}, ("p1", "p2")),
    "pressure_dependent_friction": (dict(friction_pressure_coefficient=5e-5, alpha0=24.0), {}, ("x_p",)),
    "load_compliance": (dict(load_mass=0.35, load_frequency=30.0, load_damping_ratio=0.004), {}, ("x_v",)),
    "valve_underlap": (dict(underlap_width=0.35), {}, ("x_p",)),
    "position_sensor_nonlinearity": ({}, dict(position_quadratic=-0.6, position_centre=0.07), ("x_p",)),
    "thermal_drift": (dict(beta_drift_rate=-0.08 / 30.0, alpha2_drift_rate=-0.3 / 30.0,
                           leakage_drift_rate=1e-12 / 30.0), {}, ("x_p",)),
}
TWIN_SEEDS = range(5)
TWIN_DURATION = 12.0  # s


def burst_mask(v, dt=1e-3):
    """The README's mask: |v| > 0.035 m/s or |dv/dt| > 2 m/s^2 (20 ms averages), +-0.08 s."""
    vs = uniform_filter1d(v, 20)
    a = uniform_filter1d(np.gradient(v, dt), 20)
    return binary_dilation((np.abs(vs) > 0.035) | (np.abs(a) > 2.0), np.ones(161, dtype=bool))


def best_two_seconds(d, mask, sd, dt=1e-3) -> float:
    """Largest RMS of ``d`` over the unmasked samples of a 2 s window (windows 0.25 s apart, at least half
    of them unmasked), in units of ``sd``."""
    n = int(2.0 / dt)
    best = 0.0
    for s in range(0, d.size - n + 1, 250):
        keep = ~mask[s:s + n]
        if keep.sum() >= n // 2:
            best = max(best, float(np.sqrt(np.mean(d[s:s + n][keep] ** 2))) / sd)
    return best


@pytest.fixture(scope="module")
def twins():
    return {seed: generate(duration=TWIN_DURATION, seed=seed, params=BASE) for seed in TWIN_SEEDS}


@pytest.mark.parametrize("effect", TWIN_CASES)
def test_generator_recording_differs_from_its_twin(effect, twins):
    """Each effect at its shared-recording size shows in the generator's recording: against the twin run
    without it (same seed, so the same noise) the difference is at least 5 noise levels over 2 s outside the
    bursts in the channel where the effect shows, for every one of 5 seeds (measured on 12 s, lowest over the
    seeds: hose 14.8 on the pressures, pressure-dependent friction 39, load 15 on x_v, underlap 75,
    nonlinearity 47, thermal drift 72 on x_p; the shared recordings' twins: 20, 124, 121, 69, 180, 143)."""
    plant, sensors, channels = TWIN_CASES[effect]
    for seed in TWIN_SEEDS:
        rec = generate(duration=TWIN_DURATION, seed=seed, params=BASE.replace(**plant),
                       chain=SensorChain(artefacts=SensorArtefacts(**sensors)))
        twin = twins[seed]
        mask = burst_mask(rec.truth["v_p"]) | burst_mask(twin.truth["v_p"])
        ratio = {c: best_two_seconds(getattr(rec, c) - getattr(twin, c), mask, TYPICAL_NOISE[c]) for c in channels}
        assert max(ratio.values()) >= 5.0, (effect, seed, ratio)

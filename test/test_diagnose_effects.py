"""Proof of the experimental catalogue effects on concealed synthetic data.

Each effect is injected by the generator (simulator + effect, seeded) into a
closed-loop recording: the sliding-mode controller hides it from the tracking
error. The engine fits on the step-response part and validates on the sine
part (different excitation), with the candidate list the CLI would use for
``--effects`` = the originally shipped catalogue (delay, leakage) + the effect
under test (+ its look-alike).
At two sizes each: the verdict names the effect, the main parameter is within
30 %, and the held-out NRMSE of the affected channel improves by >= 30 %.
"""
import numpy as np
import pytest

from hydraulic_ros.diagnose import generator as gen
from hydraulic_ros.diagnose.engine import diagnose
from hydraulic_ros.model.parameters import load_parameters

P = load_parameters()
DURATION = 10.0
# the catalogue shipped before these effects were proven; fixed here so that promoting an
# effect to SHIPPED does not change (or duplicate) the candidate lists of these cases
BASE = ("valve_transport_delay", "internal_leakage")


def _closed_continuous(effects, seed, duration=DURATION, fit_fraction=0.6):
    """As ``generator.generate(kind="closed")`` but with the plant's run time continuous
    over the two parts (the simulator restarts t at 0 for the second part, which resets a
    time-dependent effect): the second part's friction is rescaled so that
    alpha*(1 + r t) continues from t = T1."""
    from hydraulic_ros.control.references import Sine, Step
    from hydraulic_ros.control.sliding_mode import SlidingModeGains
    from hydraulic_ros.recording import Recording
    from hydraulic_ros.sim.closed_loop import SensorModel, simulate_closed_loop

    plant, sens = gen._inject(P, effects)
    sm = SensorModel.typical(**sens)
    rng = np.random.default_rng(seed)
    dt = 1e-3
    n = int(round(duration / dt))
    n1 = int(round(fit_fraction * n))
    gains = SlidingModeGains(lambda1=8.0, lambda2=32.0, eta=1000.0, eps=1.0)
    x0 = rng.uniform(0.05, 0.08)
    amp = rng.uniform(0.01, 0.02) * rng.choice([-1, 1])
    ra = simulate_closed_loop(plant, gains, Step(x0, amp, 0.3, 0.15), n1 * dt, dt=dt, model_params=P,
                              initial_position=x0, sensors=sm, seed=seed, n_sub=2)
    k = 1.0 + plant["friction_drift_rate"] * n1 * dt
    plant_b = plant.replace(alpha0=plant["alpha0"] * k, alpha1=plant["alpha1"] * k,
                            friction_drift_rate=plant["friction_drift_rate"] / k,
                            friction_position_gradient=plant["friction_position_gradient"] / k)
    rb = simulate_closed_loop(plant_b, gains, Sine(rng.uniform(0.005, 0.01), rng.uniform(1.0, 2.0), 0.0, x0 + amp),
                              (n - n1) * dt, dt=dt, model_params=P, initial_state=ra.state[-1].copy(),
                              sensors=sm, seed=seed + 7919, n_sub=2)
    ca, cb = ra.to_recording_columns(), rb.to_recording_columns()
    cols = {c: np.concatenate([ca[c], cb[c]]) for c in ca}
    cols["t"] = np.arange(n) * dt
    return Recording(**{c: np.asarray(v, float) for c, v in cols.items()}, source=f"continuous seed={seed}")


def _diagnose(effects, names, seed, continuous=False):
    rec = (_closed_continuous(effects, seed) if continuous
           else gen.generate(effects, kind="closed", seed=seed, duration=DURATION))
    rep, _ = diagnose(rec, P, list(BASE) + [n for n in names if n not in BASE], log=lambda m: None)
    return rep


def _main(params):
    return [v for k, v in params.items() if k != "channel"][0]


# effect, injected value, true main parameter, affected channel, seed, generator with continuous run time
CASES = [
    ("pressure_sensor_offset", ("p1", 2.0e4), 2.0e4, "p1", 2, False),
    ("pressure_sensor_offset", ("p2", -5.0e4), -5.0e4, "p2", 2, False),
    ("payload_mass", 2.0, 2.0, "x_p", 2, False),
    ("payload_mass", 8.0, 8.0, "x_p", 2, False),
    ("valve_deadband", 0.1, 0.1, "x_p", 2, False),
    ("valve_deadband", 0.3, 0.3, "x_p", 2, False),
    ("valve_asymmetry", 0.7, 0.7, "x_p", 2, False),
    ("valve_asymmetry", 1.4, 1.4, "x_p", 2, False),
    ("entrained_air", 0.1, 0.1, "p1", 2, False),
    ("entrained_air", 0.3, 0.3, "p1", 2, False),
    ("supply_pressure_drop", 2.0e10, 2.0e10, "p2", 2, False),
    ("supply_pressure_drop", 3.0e10, 3.0e10, "p2", 3, False),
    ("position_dependent_friction", 3.0, 3.0, "x_p", 2, False),
    ("position_dependent_friction", 8.0, 8.0, "x_p", 2, False),
    ("friction_drift", 0.02, 0.02, "x_p", 2, True),
    ("friction_drift", 0.05, 0.05, "x_p", 3, True),
]


@pytest.mark.parametrize("name,value,true,channel,seed,continuous", CASES,
                         ids=[f"{c[0]}-{c[2]:g}" for c in CASES])
def test_concealed_experimental_effect(name, value, true, channel, seed, continuous):
    rep = _diagnose({name: value}, [name], seed, continuous)
    v = rep["verdict"]
    assert v["effect"] == name, v["statement"]
    if isinstance(value, tuple):
        assert v["params"]["channel"] == value[0], v["params"]
    main = _main(v["params"])
    assert abs(main - true) <= 0.3 * abs(true), (main, true)
    b, i = rep["baseline"]["fit"][channel], rep["improved"]["fit"][channel]
    assert (b - i) / b >= 0.30, (channel, b, i)
    assert len(rep["candidates"]) == len(BASE) + 1


def test_payload_vs_offset_lookalike_is_reported_ambiguous():
    """On low-acceleration closed-loop data a payload is (almost) only its weight m g, a constant
    force like a pressure offset: with both candidates the verdict must name the payload, say
    "ambiguous between" and give the separating test; the payload's own fit stays right."""
    rep = _diagnose({"payload_mass": 3.0}, ["payload_mass", "pressure_sensor_offset"], seed=2)
    v = rep["verdict"]
    named = {v["effect"], v.get("ambiguous_with")}
    assert "payload_mass" in named, v["statement"]
    if v["effect"] != "payload_mass":
        assert named == {"payload_mass", "pressure_sensor_offset"}
        assert "ambiguous between" in v["statement"] and "Separating test" in v["statement"], v["statement"]
    cand = {c["effect"]: c for c in rep["candidates"]}
    assert abs(cand["payload_mass"]["params"]["mass"] - 3.0) <= 0.9
    assert cand["payload_mass"]["nrmse_gain"]["x_p"] >= 0.30

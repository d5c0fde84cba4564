"""Concealed-effect data generator: the project's simulator plus an injected effect, seeded.

A recording has two parts with different excitation (fit on the first,
validate on the second): closed loop (sliding-mode law tracking steps, then a
sine) or open loop (valve pulse doublets, then a multi-sine on the valve).
Effects are injected as plant extension parameters and/or sensor artefacts.
"""
from __future__ import annotations

import numpy as np

from ..model.parameters import load_parameters
from ..recording import Recording
from ..sim.closed_loop import SensorModel, simulate_closed_loop, simulate_open_loop

# effect name -> how it is injected: (plant parameter | "sensor:<field>")
INJECT = {
    "valve_transport_delay": "valve_delay",
    "internal_leakage": "leakage_coefficient",
    "valve_deadband": "deadband_width",
    "valve_asymmetry": "asymmetry_ratio",
    "supply_pressure_drop": "supply_droop",
    "sensor_lag": "sensor:position_lag",
    "position_dependent_friction": "friction_position_gradient",
    "friction_drift": "friction_drift_rate",
    "entrained_air": "air_fraction",
    "payload_mass": "mass",
}


def _inject(params, effects: dict):
    plant, sens = {}, {}
    for name, value in (effects or {}).items():
        if name == "pressure_sensor_offset":
            ch, off = value
            sens["offset_" + ch] = float(off)
            continue
        key = INJECT[name]
        if key.startswith("sensor:"):
            sens[key[7:]] = float(value)
        elif name == "payload_mass":
            plant["mass"] = params["mass"] + float(value)
        else:
            plant[key] = float(value)
    return params.replace(**plant) if plant else params, sens


def _open_loop_u(n1, n2, rng, dt):
    """Part 1: pulse doublets (+a, -a); part 2: zero-mean multi-sine."""
    u1 = np.zeros(n1)
    k = 200
    while k < n1 - 700:
        a = rng.uniform(1.0, 3.0) * rng.choice([-1, 1])
        w = int(rng.uniform(80, 200))
        u1[k:k + w] = a
        u1[k + w:k + 2 * w] = -a * 1.2 if a > 0 else -a * 0.8
        k += 2 * w + int(rng.uniform(150, 400))
    t = np.arange(n2) * dt
    u2 = np.zeros(n2)
    for f, a in ((0.7, 1.0), (2.3, 0.8), (5.1, 0.6)):
        u2 += a * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    return np.concatenate([u1, u2])


def generate(effects: dict | None = None, kind: str = "closed", duration: float = 12.0, seed: int = 0,
             params=None, fit_fraction: float = 0.6, sensors: SensorModel | None = None) -> Recording:
    """Seeded synthetic recording with ``effects`` ({effect name: main parameter}, for
    ``pressure_sensor_offset`` a (channel, offset Pa) pair, ``payload_mass`` the added kg)."""
    from ..control.references import Sine, Step
    from ..control.sliding_mode import SlidingModeGains

    base = params or load_parameters()
    plant, sens = _inject(base, effects)
    sm = sensors or SensorModel.typical(**sens)
    if sensors is not None and sens:
        sm = SensorModel(**{**sensors.__dict__, **sens})
    rng = np.random.default_rng(seed)
    dt = 1e-3
    n = int(round(duration / dt))
    n1 = int(round(fit_fraction * n))
    n2 = n - n1
    if kind == "open":
        u = _open_loop_u(n1, n2, rng, dt)
        r = simulate_open_loop(plant, u, dt=dt, initial_position=0.07, sensors=sm, seed=seed, n_sub=2)
        cols = r.to_recording_columns()
    else:
        gains = SlidingModeGains(lambda1=8.0, lambda2=32.0, eta=1000.0, eps=1.0)
        x0 = rng.uniform(0.05, 0.08)
        amp = rng.uniform(0.01, 0.02) * rng.choice([-1, 1])
        ra = simulate_closed_loop(plant, gains, Step(x0, amp, 0.3, 0.15), n1 * dt, dt=dt, model_params=base,
                                  initial_position=x0, sensors=sm, seed=seed, n_sub=2)
        off = x0 + amp
        ph = 0.0
        plant_b = plant
        r_drift = plant["friction_drift_rate"]
        if r_drift:  # part 2 restarts t at 0: continue alpha*(1 + r t) from t = n1*dt
            k = 1.0 + r_drift * n1 * dt
            plant_b = plant.replace(alpha0=plant["alpha0"] * k, alpha1=plant["alpha1"] * k,
                                    friction_drift_rate=r_drift / k,
                                    friction_position_gradient=plant["friction_position_gradient"] / k)
        rb = simulate_closed_loop(plant_b, gains, Sine(rng.uniform(0.005, 0.01), rng.uniform(1.0, 2.0), ph, off),
                                  n2 * dt, dt=dt, model_params=base, initial_state=ra.state[-1].copy(),
                                  sensors=sm, seed=seed + 7919, n_sub=2)
        ca, cb = ra.to_recording_columns(), rb.to_recording_columns()
        cols = {k: np.concatenate([ca[k], cb[k]]) for k in ca}
        cols["t"] = np.arange(n) * dt
    return Recording(**{k: np.asarray(v, float) for k, v in cols.items()}, source=f"generator seed={seed}")

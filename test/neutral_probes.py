"""Probes of the reference plant for test_model_structural_effects: plants, states and a short closed-loop
run whose values the code before the structural effects (commit ff50e0b) computed; the structural
effects at their neutral defaults must give the same.

Regenerate ``data/neutral_reference.npz`` from a checkout of that commit (it has none of the structural
parameters, so this file imports nothing they added)::

    PYTHONPATH=/path/to/checkout-of-ff50e0b python test/neutral_probes.py test/data/neutral_reference.npz
"""
import sys

import numpy as np


def neutral_probe_plants() -> dict:
    """The default plant and one with every pre-existing extension switched on."""
    return {"default": {},
            "extensions": dict(leakage_coefficient=1e-12, leakage_turbulent_coefficient=1e-10, deadband_width=0.05,
                               asymmetry_ratio=0.8, supply_droop=1e9, air_fraction=0.01, friction_position_gradient=2.0,
                               friction_drift_rate=0.01, valve_null_bias=0.03, friction_direction_ratio=1.3,
                               friction_bump_height=0.5, friction_bump_position=0.06, load_spring_stiffness=2000.0,
                               load_spring_position=0.07, supply_ripple_amplitude=5e4, supply_ripple_frequency=6.0)}


def neutral_probe_states(rest) -> np.ndarray:
    """States around the rest state ``rest`` (7 entries): both spool directions, both motions, sticking."""
    rng = np.random.default_rng(18)
    out = []
    for k in range(24):
        y = np.array(rest[:7], dtype=float)
        y[0] = rng.uniform(-3.0, 3.0)
        y[1] = rng.uniform(-100.0, 100.0)
        y[2] += rng.uniform(-0.04, 0.04)
        y[3] = 0.0 if k % 6 == 0 else rng.uniform(-0.03, 0.03)
        y[4] += rng.uniform(-2e5, 2e5)
        y[5] += rng.uniform(-2e5, 2e5)
        y[6] = rng.uniform(-2e-3, 2e-3)
        out.append(y)
    return np.array(out)


def neutral_values() -> dict:
    """rhs and Jacobian at the probe states, and a noisy 1 s closed-loop log, of each probe plant."""
    from hydraulic_ros.model.parameters import load_parameters
    from hydraulic_ros.model.plant import plant_jacobian, plant_rhs, rest_state
    from hydraulic_ros.sim.closed_loop import SensorModel, simulate_closed_loop
    from hydraulic_ros.sim.thesis_runs import STEP_GAINS_1KHZ, step_reference

    out = {}
    for name, changes in neutral_probe_plants().items():
        p = load_parameters().replace(**changes)
        P = p.to_array()
        Y = neutral_probe_states(rest_state(p, 0.06))
        F = np.zeros_like(Y)
        J = np.zeros((Y.shape[0], 7, 7))
        for i, y in enumerate(Y):
            u = 1.5 if i % 2 else -2.0
            plant_rhs(0.7, y, u, P, F[i])
            plant_jacobian(0.7, y, u, P, J[i])
        out[name + "_rhs"] = F
        out[name + "_jac"] = J
        r = simulate_closed_loop(p, STEP_GAINS_1KHZ, step_reference(), 1.0, sensors=SensorModel.typical(), seed=4)
        out[name + "_run"] = r.log[::10, :23]  # every 10th sample, the columns the reference runner logged
    return out


if __name__ == "__main__":
    np.savez_compressed(sys.argv[1], **neutral_values())

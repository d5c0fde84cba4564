"""Concealed-effect recordings from the project's simulator, with a rig-like sensor chain, seeded.

A recording is a closed-loop run (sliding-mode law or the thesis' proportional controller)
over a few reference segments: steps first, then a sine (the diagnosis fits on the first part
and validates on the rest). The true plant carries the injected effects (plant extension
parameters) on top of a base parameter set that may differ from what the diagnosis is told (a
model "off" by some per cent); the measured signals come from the true states through
:class:`SensorChain`: white noise, 16-bit quantisation over the rig's ranges, optional mains
hum, pressure-sensor offset and gain, the LVDT's static nonlinearity and a first- or
second-order position lag; behind hoses (``line_resistance`` > 0) the pressure sensors read the
valve ports. The controller sees the true signals with the typical noise (the pressures at the
sensors: the ports behind hoses), not the chain's artefacts. The plant is
integrated by the simulator's Rosenbrock method with ``n_sub`` substeps per 1 ms sample, not
by anything the diagnosis uses.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..model.parameters import load_parameters
from ..model.sensors import TYPICAL_NOISE
from ..recording import Recording
from ..sim.closed_loop import SensorModel, simulate_closed_loop
from .sensors import SensorArtefacts

SAMPLE = 1e-3  # s


@dataclass(frozen=True)
class SensorChain:
    """Measured = quantise(artefacts(true) + hum + noise): the artefacts (pressure offset and gain,
    the LVDT's nonlinearity x + q (x - centre)^2 and lag 1/(tau s + 1)^order) are a
    :class:`SensorArtefacts`, the diagnosis' own model of them. Noise defaults: the typical levels
    (:data:`~hydraulic_ros.model.sensors.TYPICAL_NOISE`)."""

    noise_x_p: float = TYPICAL_NOISE["x_p"]
    noise_p: float = TYPICAL_NOISE["p1"]
    noise_x_v: float = TYPICAL_NOISE["x_v"]
    bits: int = 16  # ADC: u, x_v over +-10 V; x_p over 0..0.1524 m; p1, p2 over 0..2 MPa
    hum_amplitude: float = 0.0  # Pa on both pressure channels
    hum_frequency: float = 60.0
    artefacts: SensorArtefacts = SensorArtefacts()
    pressure_noise_pole: float = 0.0  # AR(1) pole of the pressure noise (0: white; the rms stays noise_p)
    spike_rate: float = 0.0  # isolated spikes per sample on each of ``spike_channels``
    spike_size: float = 20.0  # spike amplitude in noise standard deviations (random sign)
    spike_channels: tuple = ("x_p", "p1", "p2")

    def measure(self, true: dict, rng, dt: float = SAMPLE) -> dict:
        """Measured columns from true ``x_v``, ``x_p``, ``p1``, ``p2``, ``u`` sampled every ``dt``; the
        pressure sensors read ``p1_port``, ``p2_port`` where given (hoses), else ``p1``, ``p2``."""
        art = self.artefacts
        n = true["x_p"].size
        t = np.arange(n) * dt
        x = art.measured_position(true["x_p"])
        for _ in range(art.position_lag_order if art.position_lag > 0 else 0):
            x = _lag(x, dt, art.position_lag)
        hum_phase = rng.uniform(0, 2 * np.pi)
        hum = self.hum_amplitude * np.sin(2 * np.pi * self.hum_frequency * t + hum_phase)
        out = {"x_p": _quantise(x + rng.normal(0, self.noise_x_p, n), 0.0, 0.1524, self.bits),
               "x_v": _quantise(true["x_v"] + rng.normal(0, self.noise_x_v, n), -10.0, 10.0, self.bits),
               "u": _quantise(true["u"], -10.0, 10.0, self.bits)}
        for c in ("p1", "p2"):
            p = art.measured_pressure(true.get(c + "_port", true[c]), c) + hum
            out[c] = _quantise(p + correlated_noise(rng, n, self.noise_p, self.pressure_noise_pole), 0.0, 2e6, self.bits)
        if self.spike_rate > 0.0:
            sd = {"x_p": self.noise_x_p, "x_v": self.noise_x_v, "p1": self.noise_p, "p2": self.noise_p}
            for c in self.spike_channels:
                k = np.flatnonzero(rng.random(n) < self.spike_rate)
                out[c] = out[c].copy()
                out[c][k] += self.spike_size * sd[c] * rng.choice([-1.0, 1.0], k.size)
        return out


def correlated_noise(rng, n: int, std: float, pole: float = 0.0) -> np.ndarray:
    """``n`` samples of AR(1) noise of marginal standard deviation ``std`` and pole ``pole``
    (``pole`` 0: white), started in its stationary state."""
    e = rng.normal(0.0, std, n)
    if pole == 0.0:
        return e
    from scipy.signal import lfilter

    e *= np.sqrt(1.0 - pole * pole)
    e[0] /= np.sqrt(1.0 - pole * pole)
    return lfilter([1.0], [1.0, -pole], e)


def _quantise(v, lo, hi, bits):
    if not bits:
        return v
    q = (hi - lo) / (2 ** bits)
    return lo + q * np.round((v - lo) / q)


def _lag(x, dt, tau):
    """Continuous first-order lag of a signal linear between samples (exact for that input)."""
    a = math.exp(-dt / tau)
    c = 1.0 - (tau / dt) * (1.0 - a)  # weight of the interval's end sample
    y = np.empty_like(x)
    y[0] = x[0]
    for k in range(x.size - 1):
        y[k + 1] = a * y[k] + (1.0 - a - c) * x[k] + c * x[k + 1]
    return y


def inject_effects(base, effects: dict | None):
    """The true plant and sensor-chain changes that carry ``effects`` ({name: size}, each size as its
    effect module's ``inject`` takes it: :meth:`.effects.base.Effect.inject`).

    Returns
    -------
    (PlantParameters, dict)
        The plant with the effects' plant parameters set, and the :class:`SensorArtefacts` fields
        to change.
    """
    from ..model.parameters import PARAMETER_NAMES
    from ..model.sensors import SENSOR_PARAMETERS
    from .effects import by_name

    plant, sens = {}, {}
    for name, value in (effects or {}).items():
        for k, v in by_name(name).inject(value, base).items():
            if k in PARAMETER_NAMES:
                plant[k] = v
            elif k in SENSOR_PARAMETERS:
                sens[SENSOR_PARAMETERS[k][0]] = v
            else:  # pragma: no cover - a catalogue bug (the completeness test checks every effect)
                raise ValueError(f"effect {name} injects unknown parameter {k!r}")
    return (base.replace(**plant) if plant else base), sens


def _continued(plant, t0: float):
    """The plant of a segment that starts at run time t0 while the simulator restarts t at 0:
    friction drift (alpha (1 + r t)), thermal drift (beta (1 + r t), alpha2 (1 + r t), laminar leak
    c + r t) and supply ripple (phase) carried over."""
    r = plant["friction_drift_rate"]
    changes = {}
    for name, rate in (("beta", "beta_drift_rate"), ("alpha2", "alpha2_drift_rate")):
        if plant[rate]:  # v (1 + r (t0 + t)) = v k (1 + r/k t) with k = 1 + r t0
            k = 1.0 + plant[rate] * t0
            changes.update({name: plant[name] * k, rate: plant[rate] / k})
    if plant["leakage_drift_rate"]:  # c + r (t0 + t), floored at 0 as the plant floors it
        changes["leakage_coefficient"] = max(plant["leakage_coefficient"] + plant["leakage_drift_rate"] * t0, 0.0)
    if r:
        k = 1.0 + r * t0
        changes.update(alpha0=plant["alpha0"] * k, alpha1=plant["alpha1"] * k, friction_drift_rate=r / k,
                       friction_position_gradient=plant["friction_position_gradient"] / k,
                       friction_bump_height=plant["friction_bump_height"] / k)
    if plant["supply_ripple_amplitude"]:
        ph = plant["supply_ripple_phase"] + 2 * np.pi * plant["supply_ripple_frequency"] * t0
        changes["supply_ripple_phase"] = float(math.remainder(ph, 2 * np.pi))
    return plant.replace(**changes) if changes else plant


def true_supply_pressure(plant, t, x_v, p1, p2) -> np.ndarray:
    """The plant's supply pressure at the valve per sample [Pa]: ``Ps + ripple(t)`` less ``droop`` times
    the flow drawn (:func:`..model.plant.valve_flows`, the same formula sample by sample)."""
    from ..model.plant import effective_opening, orifice_root, supply_pressure
    P = plant.to_array()
    out = np.empty(t.size)
    for k in range(t.size):
        ps0 = supply_pressure(t[k], P)
        xe, _ = effective_opening(x_v[k] - plant["valve_null_bias"], plant["deadband_width"])
        p = p1[k] if xe >= 0.0 else p2[k]
        out[k] = ps0 - plant["supply_droop"] * plant["Cv"] * abs(xe) * orifice_root(ps0 - p, plant["dP0"])
    return out


def generate(effects: dict | None = None, duration: float = 20.0, seed: int = 0, params=None,
             controller: str = "smc", model_params=None, chain: SensorChain | None = None,
             fit_fraction: float = 0.6, n_sub: int = 4, hum: float = 0.0,
             supply_sensor: bool = False) -> Recording:
    """Seeded closed-loop recording of ``params`` (default: the project's) with ``effects``
    ({name: main parameter}; forms: ``internal_leakage`` ("turbulent", c), ``sensor_lag`` (tau, 2),
    ``position_dependent_friction`` {"height", "position", "width"}, ``load_spring`` (k, x0),
    ``supply_pressure_ripple`` (amplitude, frequency), pressure sensors (channel, value),
    ``payload_mass`` kg added). ``controller`` "smc" or "p" (thesis proportional gain);
    ``model_params`` is the controller's model (default the base parameters); ``supply_sensor``:
    also record ``p_s`` (the supply pressure at the valve, through the pressure sensors' noise, hum
    and ADC)."""
    from ..control.proportional import ProportionalGains
    from ..control.references import Sine, Step
    from ..control.sliding_mode import SlidingModeGains

    base = params or load_parameters()
    plant, sens = inject_effects(base, effects)
    chain = chain or SensorChain(hum_amplitude=hum)
    if sens:
        chain = replace(chain, artefacts=chain.artefacts.with_(**sens))
    gains = (SlidingModeGains(lambda1=8.0, lambda2=32.0, eta=1000.0, eps=1.0) if controller == "smc"
             else ProportionalGains())
    rng = np.random.default_rng(seed)
    n = int(round(duration / SAMPLE))
    n_steps = int(round(fit_fraction * n))
    # steps to either side of x0, then a sine around x0 within the stepped range (no extrapolation)
    x0 = rng.uniform(0.06, 0.09)
    a1 = rng.uniform(0.015, 0.025) * rng.choice([-1, 1])
    a2 = -a1 * rng.uniform(1.6, 2.0)
    reach = min(abs(a1), abs(a1 + a2))
    half = n_steps // 2
    segments = [(Step(x0, a1, 0.3, 0.15), half), (Step(x0 + a1, a2, 0.3, 0.15), n_steps - half),
                (Sine(rng.uniform(0.5, 0.8) * reach, rng.uniform(0.8, 2.0), 0.0, x0), n - n_steps)]
    sensors = SensorModel.typical()  # what the controller sees
    logs, state, t0 = [], None, 0.0
    for i, (ref, m) in enumerate(segments):
        r = simulate_closed_loop(_continued(plant, t0), gains, ref, m * SAMPLE, dt=SAMPLE,
                                 model_params=model_params or base, initial_position=x0 if state is None else None,
                                 initial_state=state, sensors=sensors, seed=seed * 101 + i, n_sub=n_sub)
        logs.append(r)
        state = r.state[-1].copy()
        t0 += m * SAMPLE
    true = {k: np.concatenate([r[k + "_true"] for r in logs]) for k in ("x_v", "x_p", "v_p", "p1", "p2", "z")}
    if plant["line_resistance"] > 0.0:  # the pressures at the valve ports, where the sensors sit
        true.update({k: np.concatenate([r[k + "_true"] for r in logs]) for k in ("p1_port", "p2_port")})
    if plant["load_mass"] > 0.0:
        true.update({k: np.concatenate([r[k + "_true"] for r in logs]) for k in ("x_L", "v_L")})
    true["u"] = np.concatenate([r["u"] for r in logs])
    meas = chain.measure(true, rng)
    x_ref = np.concatenate([r["x_ref"] for r in logs])
    rec = Recording(t=np.arange(n) * SAMPLE, u=meas["u"], x_v=meas["x_v"], x_p=meas["x_p"], p1=meas["p1"],
                    p2=meas["p2"], x_ref=x_ref, source=f"generator seed={seed} {controller} {effects or 'clean'}")
    if supply_sensor:
        t = np.arange(n) * SAMPLE
        ps = true_supply_pressure(plant, t, true["x_v"], true.get("p1_port", true["p1"]), true.get("p2_port", true["p2"]))
        hum_ps = chain.hum_amplitude * np.sin(2 * np.pi * chain.hum_frequency * t + rng.uniform(0, 2 * np.pi))
        rec.p_s = _quantise(ps + hum_ps + rng.normal(0, chain.noise_p, n), 0.0, 2e6, chain.bits)
    rec.truth = true  # true states (x_v, x_p, v_p, p1, p2, z; p1_port, p2_port, x_L, v_L) and the true plant, for tests
    rec.true_plant = plant
    return rec


def model_off(params, factor: float = 0.1, seed: int = 0, names=("beta", "Cv", "alpha0", "alpha2", "sigma1")):
    """``params`` with ``names`` each off by +-``factor`` (random signs, seeded): a user's model that
    is close but not exact."""
    rng = np.random.default_rng(seed)
    return params.replace(**{k: params[k] * (1.0 + factor * rng.choice([-1.0, 1.0])) for k in names})

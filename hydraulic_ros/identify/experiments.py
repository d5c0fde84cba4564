"""Synthetic open-loop experiments in the thesis' shapes, simulated with the project's plant.

Command shapes (one value per 1 ms step): valve steps (3.3.1, 5.2.2), pulses
(3.3.2), slow ramps (5.2.1, 5.3), sines (3.5). :func:`simulate_recording` runs
:func:`hydraulic_ros.sim.closed_loop.simulate_open_loop` with sensor noise
(``SensorModel.typical()`` of plant-model.md by default, seeded) and returns a
:class:`hydraulic_ros.recording.Recording`.
"""
from __future__ import annotations

import numpy as np

from ..recording import Recording
from ..sim.closed_loop import SensorModel, simulate_open_loop

DT = 1e-3


def step_command(amplitude: float, duration: float, t_step: float = 0.1, dt: float = DT) -> np.ndarray:
    """Valve step eq. 3.9: 0 before ``t_step``, ``amplitude`` V after."""
    n = int(round(duration / dt))
    u = np.zeros(n)
    u[int(round(t_step / dt)):] = amplitude
    return u


def staircase_command(levels, hold: float, t_first: float = 0.1, dt: float = DT) -> np.ndarray:
    """Successive valve steps: 0 V for ``t_first``, then each level for ``hold`` s."""
    parts = [np.zeros(int(round(t_first / dt)))]
    parts += [np.full(int(round(hold / dt)), float(a)) for a in levels]
    return np.concatenate(parts)


def pulse_command(amplitude: float, width: float, duration: float, t_start: float = 0.1, dt: float = DT) -> np.ndarray:
    """Valve pulse eq. 3.14: ``amplitude`` V for ``width`` s starting at ``t_start``."""
    n = int(round(duration / dt))
    u = np.zeros(n)
    i0 = int(round(t_start / dt))
    u[i0:i0 + int(round(width / dt))] = amplitude
    return u


def ramp_command(rate: float, duration: float, t_start: float = 0.1, u_end: float | None = None, dt: float = DT):
    """Slow valve ramp (5.2.1, 5.3): 0 V until ``t_start``, then ``rate`` V/s (held at ``u_end`` if given)."""
    t = np.arange(int(round(duration / dt))) * dt
    u = np.clip(t - t_start, 0.0, None) * rate
    if u_end is not None:
        u = np.clip(u, -abs(u_end), abs(u_end))
    return u


def sine_command(amplitude: float, freq_hz: float, duration: float, offset: float = 0.0, dt: float = DT):
    """Sinusoidal open-loop test (3.5): ``offset + amplitude sin(2 pi f t)``."""
    t = np.arange(int(round(duration / dt))) * dt
    return offset + amplitude * np.sin(2 * np.pi * freq_hz * t)


def simulate_recording(params, u, initial_position: float = 0.02, sensors: SensorModel | None = None,
                       seed: int = 0, source: str = "synthetic", n_sub: int = 2) -> Recording:
    """Simulate the open-loop command ``u`` on ``params`` and return a noisy :class:`Recording`."""
    sensors = SensorModel.typical() if sensors is None else sensors
    r = simulate_open_loop(params, u, dt=DT, initial_position=initial_position, sensors=sensors, seed=seed, n_sub=n_sub)
    cols = r.to_recording_columns()
    rec = Recording(**cols, source=source)
    rec.truth = {"x_p": r["x_p_true"].copy(), "v_p": r["v_p_true"].copy(), "z": r["z_true"].copy()}
    return rec


def friction_step_set(params, amplitudes, duration: float = 2.0, seed: int = 0, initial_position: float = 0.005,
                      min_travel: float = 0.006, max_duration: float = 10.0):
    """One valve-step recording per amplitude (thesis 5.2.2), each long enough for a steady segment:
    at least ``duration`` s and ``min_travel`` m of travel (the bristles must saturate, eq. 5.5-5.10),
    at most ``max_duration`` s and 0.13 m."""
    recs = []
    for k, a in enumerate(amplitudes):
        # keep inside the stroke: the fastest steps get shorter recordings
        v_guess = abs(a) * 2.2e-3
        dur = min(max(duration, min_travel / max(v_guess, 1e-9)), max_duration, 0.13 / max(v_guess, 1e-9))
        x0 = initial_position if a >= 0 else params["stroke"] - initial_position
        recs.append(simulate_recording(params, step_command(a, dur), initial_position=x0, seed=seed + k,
                                       source=f"synthetic-step-{a:g}V"))
    return recs

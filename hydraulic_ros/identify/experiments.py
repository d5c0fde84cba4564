"""Synthetic open-loop experiments in the thesis' shapes, simulated with the project's plant.

Command shapes (one value per 1 ms step): valve steps (3.3.1, 5.2.2), pulses
(3.3.2), slow ramps (5.2.1, 5.3), sines (3.5). :func:`simulate_recording` runs
:func:`hydraulic_ros.sim.closed_loop.simulate_open_loop` with sensor noise
(``SensorModel.typical()`` of docs/design/plant_model.md by default, seeded) and returns a
:class:`hydraulic_ros.recording.Recording`.
"""
from __future__ import annotations

import numpy as np

from ..recording import Recording
from ..sim.closed_loop import SensorModel, simulate_open_loop

DT = 1e-3
#: valve steps of the friction-steps experiment (shared/recordings README): +-0.2 .. +-10 V
FRICTION_STEP_AMPLITUDES = (0.2, 0.3, 0.5, 0.8, 1.1, 1.6, 2.4, 3.5, 5.0, 7.0, 10.0)


def step_command(amplitude: float, duration: float, t_step: float = 0.1, dt: float = DT) -> np.ndarray:
    """Valve step eq. 3.9: 0 before ``t_step``, ``amplitude`` V after.

    Parameters
    ----------
    amplitude : float
        Step height [V].
    duration : float
        Length [s].
    t_step : float, optional
        Time of the step [s].
    dt : float, optional
        Sample interval [s].

    Returns
    -------
    numpy.ndarray
        Command per sample [V].
    """
    n = int(round(duration / dt))
    u = np.zeros(n)
    u[int(round(t_step / dt)):] = amplitude
    return u


def staircase_command(levels, hold: float, t_first: float = 0.1, dt: float = DT) -> np.ndarray:
    """Successive valve steps: 0 V for ``t_first``, then each level for ``hold`` s.

    Parameters
    ----------
    levels : iterable of float
        Command levels [V].
    hold : float
        Time per level [s].
    t_first : float, optional
        Time at 0 V first [s].
    dt : float, optional
        Sample interval [s].

    Returns
    -------
    numpy.ndarray
        Command per sample [V].
    """
    parts = [np.zeros(int(round(t_first / dt)))]
    parts += [np.full(int(round(hold / dt)), float(a)) for a in levels]
    return np.concatenate(parts)


def pulse_command(amplitude: float, width: float, duration: float, t_start: float = 0.1, dt: float = DT) -> np.ndarray:
    """Valve pulse eq. 3.14: ``amplitude`` V for ``width`` s starting at ``t_start``.

    Parameters
    ----------
    amplitude : float
        Pulse height [V].
    width : float
        Pulse length [s].
    duration : float
        Length [s].
    t_start : float, optional
        Start of the pulse [s].
    dt : float, optional
        Sample interval [s].

    Returns
    -------
    numpy.ndarray
        Command per sample [V].
    """
    n = int(round(duration / dt))
    u = np.zeros(n)
    i0 = int(round(t_start / dt))
    u[i0:i0 + int(round(width / dt))] = amplitude
    return u


def ramp_command(rate: float, duration: float, t_start: float = 0.1, u_end: float | None = None, dt: float = DT):
    """Slow valve ramp (5.2.1, 5.3): 0 V until ``t_start``, then ``rate`` V/s (held at ``u_end`` if given).

    Parameters
    ----------
    rate : float
        Ramp rate [V/s].
    duration : float
        Length [s].
    t_start : float, optional
        Start of the ramp [s].
    u_end : float, optional
        Level the ramp stops at [V] (None: no limit).
    dt : float, optional
        Sample interval [s].

    Returns
    -------
    numpy.ndarray
        Command per sample [V].
    """
    t = np.arange(int(round(duration / dt))) * dt
    u = np.clip(t - t_start, 0.0, None) * rate
    if u_end is not None:
        u = np.clip(u, -abs(u_end), abs(u_end))
    return u


def sine_command(amplitude: float, freq_hz: float, duration: float, offset: float = 0.0, dt: float = DT):
    """Sinusoidal open-loop test (3.5): ``offset + amplitude sin(2 pi f t)``.

    Parameters
    ----------
    amplitude : float
        Amplitude [V].
    freq_hz : float
        Frequency [Hz].
    duration : float
        Length [s].
    offset : float, optional
        Offset [V].
    dt : float, optional
        Sample interval [s].

    Returns
    -------
    numpy.ndarray
        Command per sample [V].
    """
    t = np.arange(int(round(duration / dt))) * dt
    return offset + amplitude * np.sin(2 * np.pi * freq_hz * t)


def simulate_recording(params, u, initial_position: float = 0.02, sensors: SensorModel | None = None,
                       seed: int = 0, source: str = "synthetic", n_sub: int = 2) -> Recording:
    """Simulate the open-loop command ``u`` on ``params`` and return a noisy :class:`Recording`.

    Parameters
    ----------
    params : PlantParameters
        The plant.
    u : array_like
        Valve command per 1 ms sample [V].
    initial_position : float, optional
        Start position at rest [m].
    sensors : SensorModel, optional
        Measurement model (None: ``SensorModel.typical()``).
    seed : int, optional
        Noise seed.
    source : str, optional
        ``Recording.source``.
    n_sub : int, optional
        Integrator substeps per sample.

    Returns
    -------
    Recording
        The measured signals (SI units).
    """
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
    at most ``max_duration`` s and 0.13 m.

    Parameters
    ----------
    params : PlantParameters
        The plant.
    amplitudes : iterable of float
        Valve step heights [V].
    duration : float, optional
        Shortest recording [s].
    seed : int, optional
        Noise seed of the first recording (then + 1 per recording).
    initial_position : float, optional
        Start position [m].
    min_travel : float, optional
        Shortest travel [m].
    max_duration : float, optional
        Longest recording [s].

    Returns
    -------
    list of Recording
        One per amplitude.
    """
    recs = []
    for k, a in enumerate(amplitudes):
        # keep inside the stroke: the fastest steps get shorter recordings
        v_guess = abs(a) * 2.2e-3
        dur = min(max(duration, min_travel / max(v_guess, 1e-9)), max_duration, 0.13 / max(v_guess, 1e-9))
        x0 = initial_position if a >= 0 else params["stroke"] - initial_position
        recs.append(simulate_recording(params, step_command(a, dur), initial_position=x0, seed=seed + k,
                                       source=f"synthetic-step-{a:g}V"))
    return recs


def adc_sensors(stroke: float = 0.1524, bits: int = 16, pressure_range: float = 2.0e6, **kw) -> SensorModel:
    """Typical sensor noise (docs/design/plant_model.md) plus ``bits``-bit quantisation over the ranges of the shared
    recordings' README: +-10 V (u, x_v), 0..stroke (x_p), 0..``pressure_range`` Pa (p1, p2).

    Parameters
    ----------
    stroke : float, optional
        Position range [m].
    bits : int, optional
        ADC resolution.
    pressure_range : float, optional
        Pressure range [Pa].
    **kw
        Further ``SensorModel.typical`` overrides (SI units).

    Returns
    -------
    SensorModel
        The measurement model.
    """
    levels = 2 ** bits
    return SensorModel.typical(quant_x_p=stroke / levels, quant_p1=pressure_range / levels,
                               quant_p2=pressure_range / levels, quant_x_v=20.0 / levels, **kw)


def friction_step_recordings(params, amplitudes=FRICTION_STEP_AMPLITUDES, both_directions: bool = True,
                             sensors: SensorModel | None = None, seed: int = 0, n_sub: int = 2,
                             end_margin: float = 0.015, max_travel: float = 0.115, max_duration: float = 8.0,
                             t_step: float = 0.3):
    """The friction-steps experiment (shared/recordings README): one open-loop valve step per amplitude from
    rest ``end_margin`` from one end of the stroke (the bottom for positive steps), each until the piston has
    travelled ``max_travel`` or ``max_duration`` s have passed. Returns [Recording].

    Parameters
    ----------
    params : PlantParameters
        The plant.
    amplitudes : iterable of float, optional
        Valve step heights [V].
    both_directions : bool, optional
        Also the negative steps.
    sensors : SensorModel, optional
        Measurement model (None: ``SensorModel.typical()``).
    seed : int, optional
        Noise seed of the first recording.
    n_sub : int, optional
        Integrator substeps per sample.
    end_margin : float, optional
        Start distance from the end of the stroke [m].
    max_travel : float, optional
        Travel after which a recording ends [m].
    max_duration : float, optional
        Longest recording [s].
    t_step : float, optional
        Time of the step [s].

    Returns
    -------
    list of Recording
        One per step.
    """
    amps = list(amplitudes) + ([-a for a in amplitudes] if both_directions else [])
    recs = []
    for k, a in enumerate(amps):
        x0 = end_margin if a >= 0 else params["stroke"] - end_margin
        rec = simulate_recording(params, step_command(a, max_duration, t_step=t_step), initial_position=x0,
                                 sensors=sensors, seed=seed + k, source=f"synthetic-step-{a:+g}V", n_sub=n_sub)
        far = np.flatnonzero(np.abs(rec.truth["x_p"] - x0) >= max_travel)
        if far.size:
            rec = _truncate(rec, int(far[0]) + 1)
        recs.append(rec)
    return recs


#: the bulk-modulus experiment's sines (thesis 3.5): (amplitude V, frequency Hz), 6 s each from 30 mm
BULK_MODULUS_SINES = ((3.0, 0.5), (6.0, 1.0))
#: friction values 20-50 % off the thesis rig's, the start of the friction-map accuracy runs on the
#: project's own simulator (docs/guide/tools.md, friction map)
FRICTION_NOMINAL_OFF = {"alpha0": 70.0, "alpha1": 230.0, "alpha2": 1100.0, "v_s": 4.0e-3, "sigma0": 6.0e4,
                        "sigma1": 5.0e3}


def bulk_modulus_recordings(params, seed: int = 0, sensors: SensorModel | None = None, n_sub: int = 2,
                            duration: float = 6.0):
    """The sinusoidal open-loop tests of the bulk-modulus experiment (:data:`BULK_MODULUS_SINES`).

    Parameters
    ----------
    params : PlantParameters
        The true plant.
    seed : int
        Noise seed of the first recording; recording ``k`` uses ``seed + k``.
    sensors : SensorModel, optional
        Sensor chain (default ``SensorModel.typical()``).
    n_sub : int
        Initial substeps per 1 ms sample of the simulator.
    duration : float
        Length of each recording [s].

    Returns
    -------
    list of Recording
    """
    return [simulate_recording(params, sine_command(a, f, duration), initial_position=0.03, sensors=sensors,
                               seed=seed + k, source=f"sine-{a:g}V-{f:g}Hz", n_sub=n_sub)
            for k, (a, f) in enumerate(BULK_MODULUS_SINES)]


def nominal_off(truth, friction_off: dict | None = None, beta_scale: float = 1.1, cv_scale: float = 0.9):
    """The identification's start parameters: ``truth`` with the friction of ``friction_off`` (default
    :data:`FRICTION_NOMINAL_OFF`) and beta, Cv scaled (10 % off by default), geometry and mass exact.

    Parameters
    ----------
    truth : PlantParameters
        The plant the recordings come from.
    friction_off : dict, optional
        Friction parameters of the start point (SI units: N, N s/m, m/s, N/m).
    beta_scale, cv_scale : float
        Factors on the true bulk modulus [Pa] and valve coefficient.

    Returns
    -------
    PlantParameters
    """
    off = FRICTION_NOMINAL_OFF if friction_off is None else friction_off
    return truth.replace(**off, beta=beta_scale * truth["beta"], Cv=cv_scale * truth["Cv"])


def _truncate(rec: Recording, n: int) -> Recording:
    cols = {c: getattr(rec, c)[:n] for c in ("t", "u", "x_v", "x_p", "p1", "p2")}
    out = Recording(**cols, source=rec.source)
    out.truth = {k: v[:n] for k, v in rec.truth.items()}
    return out

"""Fixed-step simulation runners (numba): closed loop, open loop, batch.

Each control period ``dt`` (default 1 ms): sample and measure the plant (with
optional seeded noise, quantisation and the sensor artefacts of
:class:`~hydraulic_ros.model.sensors.SensorArtefacts`; behind a hose the pressure
sensors read the valve ports), correct the sample with what the controller's model
knows (:mod:`hydraulic_ros.control.sample_correction`), run the friction estimator
and the control law (the same numba functions the ROS nodes call), then advance
the plant with the command held (adaptive Rodas3 substeps, see ``integrator``; a
step that cannot be computed raises IntegrationError). A valve transport delay in
the parameters shifts the held command exactly.

Log columns are ``LOG_COLUMNS``; :class:`SimResult` wraps them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from ..control.estimators import FE_F, FE_V, FE_Z, N_FE, estimator_config
from ..control.references import REF_START, reference_eval
from ..control.sample_correction import control_step, corrects_samples
from ..control.sliding_mode import CO_B, CO_F_HAT, CO_S, CO_U_LIN, CO_U_ROB, N_CO
from ..model.parameters import IDX_VDELAY
from ..model.plant import (
    N_STATE, VL, VP, XL, XP, XV, plant_layout, pressure_sensor_slots, rest_state, state_in_layout, structural_states,
)
from ..model.sensors import N_SA, TYPICAL_NOISE, SensorArtefacts, sense, settle_lag
from .integrator import advance, friction_dissipation, integration_error, integrator_stats, workspace_for

LOG_COLUMNS = (
    "t", "x_v_true", "x_v_dot_true", "x_p_true", "v_p_true", "p1_true", "p2_true", "z_true",
    "x_p", "p1", "p2", "x_v", "u", "u_linear", "u_robust", "s", "x_ref", "v_hat", "F_f_hat",
    "z_hat", "f_hat", "b", "friction_dissipation",
    # structural plant: the pressures at the valve ports (the chambers' without a hose) and the
    # compliant load's position and velocity (the piston's when rigid)
    "p1_port_true", "p2_port_true", "x_L_true", "v_L_true",
)
L = {name: i for i, name in enumerate(LOG_COLUMNS)}
N_LOG = len(LOG_COLUMNS)
_STRUCTURAL_COLUMNS = [L["p1_port_true"], L["p2_port_true"], L["x_L_true"], L["v_L_true"]]

# sensor configuration slots: noise stds and quantisation steps, then the artefacts (SA_* slots)
SC_STD_XP, SC_STD_P1, SC_STD_P2, SC_STD_XV, SC_Q_XP, SC_Q_P1, SC_Q_P2, SC_Q_XV, SC_ARTEFACTS = range(9)
N_SC = SC_ARTEFACTS + N_SA
_ARTEFACT_FIELDS = tuple(SensorArtefacts.__dataclass_fields__)


@dataclass(frozen=True)
class SensorModel:
    """Measurement model: white noise std [SI] and quantisation step [SI] (0 = none) per channel,
    and the deterministic sensor artefacts (pressure offset and gain, LVDT nonlinearity and lag:
    :class:`~hydraulic_ros.model.sensors.SensorArtefacts`, applied before the noise)."""

    noise_x_p: float = 0.0
    noise_p1: float = 0.0
    noise_p2: float = 0.0
    noise_x_v: float = 0.0
    quant_x_p: float = 0.0
    quant_p1: float = 0.0
    quant_p2: float = 0.0
    quant_x_v: float = 0.0
    artefacts: SensorArtefacts = SensorArtefacts()

    @classmethod
    def typical(cls, **kw) -> "SensorModel":
        """Noise levels of docs/design/plant_model.md (:data:`~hydraulic_ros.model.sensors.TYPICAL_NOISE`);
        ``kw`` sets fields, and :class:`SensorArtefacts` fields (``offset_p1``, ``position_lag``, ...)
        go into ``artefacts``."""
        art = {k: kw.pop(k) for k in list(kw) if k in _ARTEFACT_FIELDS}
        base = dict(noise_x_p=TYPICAL_NOISE["x_p"], noise_p1=TYPICAL_NOISE["p1"], noise_p2=TYPICAL_NOISE["p2"],
                    noise_x_v=TYPICAL_NOISE["x_v"])
        base.update(kw)
        if art:
            base["artefacts"] = base.get("artefacts", SensorArtefacts()).with_(**art)
        return cls(**base)

    def to_array(self) -> np.ndarray:
        """Flat array for the kernels (``SC_*`` slots, the artefacts from ``SC_ARTEFACTS`` on)."""
        return np.concatenate([np.array([self.noise_x_p, self.noise_p1, self.noise_p2, self.noise_x_v,
                                         self.quant_x_p, self.quant_p1, self.quant_p2, self.quant_x_v], dtype=float),
                               self.artefacts.to_array()])


@njit(cache=True, error_model="numpy")
def _quantise(v, q):
    if q > 0.0:
        return q * np.floor(v / q + 0.5)
    return v


@njit(cache=True, error_model="numpy")
def _noise(std):
    if std > 0.0:
        return std * np.random.standard_normal()
    return 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _measure(y, sc, sa, lag_state, dt, i1, i2, meas):
    """Measured (x_p, p1, p2, x_v) of the true state y: the sensor artefacts ``sa`` (the tail of
    ``sc``; :func:`~hydraulic_ros.model.sensors.sense`, the pressures read at state slots i1, i2),
    then noise and quantisation; lag_state carries the position lag's stages."""
    sense(y[XP], y[i1], y[i2], sa, lag_state, dt, meas)
    meas[0] = _quantise(meas[0] + _noise(sc[SC_STD_XP]), sc[SC_Q_XP])
    meas[1] = _quantise(meas[1] + _noise(sc[SC_STD_P1]), sc[SC_Q_P1])
    meas[2] = _quantise(meas[2] + _noise(sc[SC_STD_P2]), sc[SC_Q_P2])
    meas[3] = _quantise(y[XV] + _noise(sc[SC_STD_XV]), sc[SC_Q_XV])


@njit(cache=True, error_model="numpy")
def _start_sensors(y, sc, P):
    """(the artefacts' part of sc, lag stages settled at y, state slots of the pressures at the
    sensors and of the load's motion: x_L, v_L, or x_p, v_p when rigid) for a run of the plant P from y."""
    sa = sc[SC_ARTEFACTS:]
    lag = np.zeros(2)
    settle_lag(lag, y[XP], sa)
    i1, i2 = pressure_sensor_slots(P, y.shape[0])
    _, load = structural_states(P, y.shape[0])
    slots = np.array([i1, i2, XL if load else XP, VL if load else VP])
    return sa, lag, slots


@njit(cache=True, error_model="numpy")
def _advance_delayed(t, y, u_hist, k, dt, n_sub, P, ws, u_before=0.0):
    """Advance over [t, t+dt] applying the command delayed by P[IDX_VDELAY] (u_hist[j] = u at step j;
    ``u_before`` is the command before step 0: 0 V for a run from rest, the first sample for a replay).
    Returns :func:`~hydraulic_ros.sim.integrator.advance`'s code: > 0 done, < 0 failed (y is then the
    last accepted state and ``ws`` holds the time and reason)."""
    d = P[IDX_VDELAY]
    if d <= 0.0:
        return advance(t, y, u_hist[k], dt, n_sub, P, ws)
    nd = int(np.floor(d / dt + 1e-9))
    frac = d / dt - nd
    i_new = k - nd
    i_old = i_new - 1
    u_new = u_hist[i_new] if i_new >= 0 else u_before
    u_old = u_hist[i_old] if i_old >= 0 else u_before
    if frac > 1e-9:
        n1 = max(1, int(np.ceil(n_sub * frac)))
        code = advance(t, y, u_old, frac * dt, n1, P, ws)
        if code < 0:
            return code
        n2 = max(1, n_sub - n1)
        return advance(t + frac * dt, y, u_new, (1.0 - frac) * dt, n2, P, ws)
    return advance(t, y, u_new, dt, n_sub, P, ws)


@njit(cache=True, error_model="numpy", inline="always")
def _log_sample(row, t, y, meas, u, ws, slots):
    """Time, true state, measurements and command into a log row (LOG_COLUMNS 0-12), the
    energy the friction has dissipated so far (column 22, kept by the integrator in ``ws``) and the
    structural columns 23-26 (the state at ``slots``: the pressures at the sensors, the load's motion)."""
    row[22] = friction_dissipation(ws)
    row[0] = t
    for i in range(N_STATE):
        row[1 + i] = y[i]
    for i in range(4):
        row[8 + i] = meas[i]
    row[12] = u
    for i in range(4):
        row[23 + i] = y[slots[i]]


@njit(cache=True, error_model="numpy")
def closed_loop_kernel(P_plant, P_model, ctrl, est_cfg, ref, y, n_steps, dt, n_sub, sc, sa_model, seed, ws, log):
    """Closed-loop run from the state ``y`` (advanced in place); fills ``log`` (n_steps, N_LOG).
    ``sa_model``: the sensor artefacts the controller undoes (``SensorArtefacts.to_array``).

    Returns the number of completed steps: ``n_steps``, or the index k of the step the integrator
    could not compute (row k holds its sample and command; ``y`` and ``ws`` the failure).

    Parameters
    ----------
    P_plant, P_model : numpy.ndarray
        Parameter arrays of the true plant and of the controller's model (SI units).
    ctrl, est_cfg, ref : numpy.ndarray
        Controller, estimator and reference arrays (their ``to_array``).
    y : numpy.ndarray
        Plant state (SI units), advanced in place.
    n_steps : int
        Number of control steps.
    dt : float
        Control period [s].
    n_sub : int
        Substeps per control step.
    sc : numpy.ndarray
        Sensor configuration (``SensorModel.to_array()``: noise stds and quantisation steps in SI units).
    sa_model : numpy.ndarray
        Sensor artefacts the controller undoes.
    seed : int
        Noise seed (< 0: no reseeding).
    ws : numpy.ndarray
        Integrator workspace (:func:`~hydraulic_ros.sim.integrator.workspace_for`).
    log : numpy.ndarray
        Output (n_steps, N_LOG), columns ``LOG_COLUMNS`` (SI units).

    Returns
    -------
    int
        Completed steps.
    """
    if seed >= 0:
        np.random.seed(seed)
    est = np.zeros(N_FE)
    out = np.zeros(N_CO)
    meas = np.zeros(4)
    corr = np.zeros(5)
    sa, lag, slots = _start_sensors(y, sc, P_plant)
    i1, i2 = slots[0], slots[1]
    correct = corrects_samples(P_model, sa_model)
    u_hist = np.zeros(n_steps)
    u = 0.0  # the valve is closed before the first command
    for k in range(n_steps):
        t = k * dt
        _measure(y, sc, sa, lag, dt, i1, i2, meas)
        xd, xd1, xd2, xd3 = reference_eval(ref, t)
        row = log[k]
        u = control_step(ctrl, P_model, est_cfg, sa_model, correct, est, meas[0], meas[1], meas[2], u, dt, xd, xd1,
                         xd2, xd3, corr, out)
        u_hist[k] = u
        _log_sample(row, t, y, meas, u, ws, slots)
        row[13] = out[CO_U_LIN]
        row[14] = out[CO_U_ROB]
        row[15] = out[CO_S]
        row[16] = xd
        row[17] = est[FE_V]
        row[18] = est[FE_F]
        row[19] = est[FE_Z]
        row[20] = out[CO_F_HAT]
        row[21] = out[CO_B]
        if _advance_delayed(t, y, u_hist, k, dt, n_sub, P_plant, ws) < 0:
            return k
    return n_steps


@njit(cache=True, error_model="numpy")
def open_loop_kernel(P_plant, u_seq, y, dt, n_sub, sc, seed, ws, log):
    """Open-loop run from ``y`` (in place) with the command sequence u_seq (one value per step).
    Returns the number of completed steps (as :func:`closed_loop_kernel`).

    Parameters
    ----------
    P_plant : numpy.ndarray
        Parameter array of the plant (SI units).
    u_seq : numpy.ndarray
        Valve commands [V], one per step.
    y : numpy.ndarray
        Plant state (SI units), advanced in place.
    dt : float
        Step length [s].
    n_sub : int
        Substeps per step.
    sc : numpy.ndarray
        Sensor configuration (``SensorModel.to_array()``).
    seed : int
        Noise seed (< 0: no reseeding).
    ws : numpy.ndarray
        Integrator workspace.
    log : numpy.ndarray
        Output (len(u_seq), N_LOG), columns ``LOG_COLUMNS`` (SI units).

    Returns
    -------
    int
        Completed steps.
    """
    if seed >= 0:
        np.random.seed(seed)
    meas = np.zeros(4)
    sa, lag, slots = _start_sensors(y, sc, P_plant)
    i1, i2 = slots[0], slots[1]
    n_steps = u_seq.shape[0]
    for k in range(n_steps):
        t = k * dt
        _measure(y, sc, sa, lag, dt, i1, i2, meas)
        _log_sample(log[k], t, y, meas, u_seq[k], ws, slots)
        if _advance_delayed(t, y, u_seq, k, dt, n_sub, P_plant, ws) < 0:
            return k
    return n_steps


@njit(cache=True, parallel=True)
def closed_loop_batch_kernel(P_batch, P_model, ctrl, est_cfg, ref, ys, n_steps, dt, n_sub, sc, wss, done, out):
    """Closed loop for each row of P_batch (noise-free) from ys[b] (in place, workspace wss[b]);
    out[b] = (x_p_true, x_ref, u) per step, done[b] the completed steps.

    Parameters
    ----------
    P_batch : numpy.ndarray
        (n_variants, N_P) parameter arrays of the true plants (SI units).
    P_model : numpy.ndarray
        Parameter array of the controller's model.
    ctrl, est_cfg, ref : numpy.ndarray
        Controller, estimator and reference arrays.
    ys : numpy.ndarray
        (n_variants, n_states) plant states, advanced in place.
    n_steps : int
        Control steps.
    dt : float
        Control period [s].
    n_sub : int
        Substeps per control step.
    sc : numpy.ndarray
        Sensor configuration (its artefacts are undone by the controller; no noise).
    wss : numpy.ndarray
        One integrator workspace per variant.
    done : numpy.ndarray
        Output: completed steps per variant.
    out : numpy.ndarray
        Output (n_variants, n_steps, 3): x_p true [m], x_ref [m], u [V].
    """
    nb = P_batch.shape[0]
    sa_model = sc[SC_ARTEFACTS:]
    for b in prange(nb):
        log = np.zeros((n_steps, N_LOG))
        done[b] = closed_loop_kernel(P_batch[b], P_model, ctrl, est_cfg, ref, ys[b], n_steps, dt, n_sub, sc, sa_model,
                                     -1, wss[b], log)
        for k in range(n_steps):
            out[b, k, 0] = log[k, 3]
            out[b, k, 1] = log[k, 16]
            out[b, k, 2] = log[k, 12]


@dataclass
class SimResult:
    """Simulation log: ``columns[name]`` arrays (names of ``LOG_COLUMNS``), SI units."""

    log: np.ndarray
    dt: float
    meta: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.log[:, L[name]]

    @property
    def t(self) -> np.ndarray:
        """Sample times [s] (log column 0)."""
        return self.log[:, 0]

    @property
    def state(self) -> np.ndarray:
        """True state per sample in the plant's layout: (n, 7) x_v, x_v', x_p, v_p, p1, p2, z, or
        (n, 11) with the port pressures and the load's position and velocity of a structural plant
        (``model.plant.plant_layout``); a row continues a run as ``initial_state``."""
        if self.meta.get("n_state", N_STATE) > N_STATE:
            return np.concatenate([self.log[:, 1:8], self.log[:, _STRUCTURAL_COLUMNS]], axis=1)
        return self.log[:, 1:8]

    def to_recording_columns(self) -> dict:
        """Columns of the recording format (docs/guide/recordings.md): measured signals."""
        cols = {"t": self.t, "u": self["u"], "x_v": self["x_v"], "x_p": self["x_p"], "p1": self["p1"], "p2": self["p2"]}
        if self.meta.get("closed_loop"):
            cols["x_ref"] = self["x_ref"]
        return cols


def _as_array(obj):
    return obj.to_array() if hasattr(obj, "to_array") else np.asarray(obj, dtype=float)


def _check_run(done: int, n: int, ws, y, what: str = "") -> None:
    """Raise the integrator's IntegrationError if a kernel stopped before step n."""
    if done < n:
        err = integration_error(ws, y)
        if what:
            err = type(err)(f"{what}: {err}", t=err.t, state=err.state)
        raise err


def _initial_state(params, initial_state, position: float) -> np.ndarray:
    """The start state in the layout of ``params``: ``initial_state`` (7 or 11 entries) or the rest state."""
    if initial_state is None:
        return rest_state(params, position)
    return state_in_layout(params, initial_state)


def simulate_closed_loop(params, controller, reference, duration: float, dt: float = 1e-3, model_params=None,
                         estimator=None, initial_position: float | None = None, initial_state=None,
                         sensors: SensorModel | None = None, seed: int = -1, n_sub: int = 1,
                         rtol: float | None = None, atol=None,
                         model_sensors: SensorArtefacts | None = None) -> SimResult:
    """Closed-loop run of ``controller`` (SlidingModeGains / ProportionalGains) tracking ``reference``.

    Parameters
    ----------
    params : PlantParameters
        The true plant (a structural one runs in its 11-state layout).
    controller, reference
        Gains and reference (objects with ``to_array``).
    duration, dt : float
        Run length and control period [s].
    model_params : PlantParameters, optional
        The controller's model (default: the plant's); its hose resistance corrects the measured
        port pressures, its friction forms and valve model enter the estimator and the law.
    sensors : SensorModel, optional
        Noise, quantisation and sensor artefacts of the measurements (default: exact).
    model_sensors : SensorArtefacts, optional
        The sensor artefacts the controller knows and undoes on every sample (default: none).
    initial_position, initial_state
        Start at rest at this position [m] (default: the reference's start) or in this state.
    seed, n_sub, rtol, atol
        Noise seed (< 0: no reseeding), substeps per control step, integrator tolerances
        (default ``integrator.RTOL``/``ATOL``).

    Returns
    -------
    SimResult
        The log; raises :class:`~hydraulic_ros.exceptions.IntegrationError` (time and state of the
        failing step) if a step cannot be computed to the tolerance."""
    if not (duration > 0 and np.isfinite(duration)):
        raise ValueError(f"duration = {duration} must be > 0 s")
    if not (dt > 0 and np.isfinite(dt)):
        raise ValueError(f"dt = {dt} must be > 0 s")
    model_params = model_params or params
    ref = _as_array(reference)
    y = _initial_state(params, initial_state, ref[REF_START] if initial_position is None else initial_position)
    n = int(round(duration / dt))
    log = np.zeros((n, N_LOG))
    est_cfg = estimator if estimator is not None else estimator_config()
    sc = (sensors or SensorModel()).to_array()
    sa_model = (model_sensors or SensorArtefacts()).to_array()
    ws = workspace_for(params, rtol, atol)
    done = closed_loop_kernel(params.to_array(), model_params.to_array(), _as_array(controller), _as_array(est_cfg),
                              ref, y, n, float(dt), int(n_sub), sc, sa_model, int(seed), ws, log)
    _check_run(done, n, ws, y)
    return SimResult(log, dt, {"closed_loop": True, "n_state": y.shape[0], **integrator_stats(ws)})


def simulate_open_loop(params, u, dt: float = 1e-3, initial_position: float = 0.05, initial_state=None,
                       sensors: SensorModel | None = None, seed: int = -1, n_sub: int = 1,
                       rtol: float | None = None, atol=None) -> SimResult:
    """Open-loop run with the valve command sequence ``u`` [V], one value per step ``dt``
    (raises IntegrationError as :func:`simulate_closed_loop`).

    Parameters
    ----------
    params : PlantParameters
        The plant.
    u : array_like
        Valve commands [V], one per step (non-empty, 1-D).
    dt : float, optional
        Step length [s].
    initial_position : float, optional
        Start at rest at this piston position [m] ...
    initial_state : array_like, optional
        ... or in this state (SI units).
    sensors : SensorModel, optional
        Noise, quantisation and artefacts of the measurements (default: exact).
    seed, n_sub, rtol, atol
        Noise seed (< 0: no reseeding), substeps per step, integrator tolerances.

    Returns
    -------
    SimResult
        The log (SI units).

    Raises
    ------
    ValueError
        If ``u`` is empty or not 1-D.
    IntegrationError
        If a step cannot be computed to the tolerance.
    """
    u = np.ascontiguousarray(u, dtype=float)
    if u.ndim != 1 or u.size == 0:
        raise ValueError("u must be a non-empty 1-D sequence of valve commands [V]")
    y = _initial_state(params, initial_state, initial_position)
    log = np.zeros((u.size, N_LOG))
    sc = (sensors or SensorModel()).to_array()
    ws = workspace_for(params, rtol, atol)
    done = open_loop_kernel(params.to_array(), u, y, float(dt), int(n_sub), sc, int(seed), ws, log)
    _check_run(done, u.size, ws, y)
    return SimResult(log, dt, {"closed_loop": False, "n_state": y.shape[0], **integrator_stats(ws)})


def simulate_batch(param_sets, controller, reference, duration: float, dt: float = 1e-3, model_params=None,
                   estimator=None, initial_position: float | None = None, n_sub: int = 1,
                   rtol: float | None = None, atol=None) -> np.ndarray:
    """Noise-free closed loop for many plants at once (numba prange over the variants).
    Returns (n_variants, n_steps, 3): true x_p, x_ref, u. Raises IntegrationError naming the
    first variant that failed; all variants must share one state layout (``model.plant.plant_layout``).

    Parameters
    ----------
    param_sets : sequence of PlantParameters
        The true plants.
    controller, reference
        Gains and reference (objects with ``to_array``).
    duration, dt : float
        Run length and control period [s].
    model_params : PlantParameters, optional
        The controller's model (default: the first plant).
    estimator : numpy.ndarray, optional
        Estimator configuration (default: :func:`~hydraulic_ros.control.estimators.estimator_config`).
    initial_position : float, optional
        Start at rest at this position [m] (default: the reference's start).
    n_sub, rtol, atol
        Substeps per control step, integrator tolerances.

    Returns
    -------
    numpy.ndarray
        (n_variants, n_steps, 3): x_p true [m], x_ref [m], u [V].

    Raises
    ------
    ValueError
        If the variants mix state layouts.
    IntegrationError
        Naming the first variant that failed.
    """
    layouts = {plant_layout(p) for p in param_sets}
    if len(layouts) > 1:
        raise ValueError(f"simulate_batch: the variants mix plant layouts {sorted(layouts)} (states, dense); "
                         "run structural plants in a batch of their own")
    model_params = model_params or param_sets[0]
    ref = _as_array(reference)
    x0 = ref[REF_START] if initial_position is None else initial_position
    nb = len(param_sets)
    ys = np.array([rest_state(p, x0) for p in param_sets])
    n = int(round(duration / dt))
    Pb = np.array([p.to_array() for p in param_sets])
    out = np.zeros((nb, n, 3))
    est_cfg = estimator if estimator is not None else estimator_config()
    ws0 = workspace_for(param_sets[0], rtol, atol)
    wss = np.repeat(ws0[None], nb, axis=0)
    done = np.zeros(nb, dtype=np.int64)
    closed_loop_batch_kernel(Pb, model_params.to_array(), _as_array(controller), _as_array(est_cfg), ref, ys, n,
                             float(dt), int(n_sub), SensorModel().to_array(), wss, done, out)
    for b in range(nb):
        _check_run(int(done[b]), n, wss[b], ys[b], f"variant {b}")
    return out

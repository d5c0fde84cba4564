"""The sensor chain: what the pressure sensors and the piston LVDT do to the true signals.

:class:`SensorArtefacts` is the one description of its deterministic part (diagnosis estimates
it, plant_sim and the simulator's runner apply it to their measurements, the controller undoes
the pressure part and the position nonlinearity): measured ``p_i = gain_i * p_i + offset_i``
[Pa] and measured ``x_p = H(s) N(x_p)`` with the LVDT's static nonlinearity
``N(x) = x + q (x - centre)^2`` and its signal lag ``H = 1/(tau s + 1)^order``. Neutral values
(offset 0, gain 1, q 0, tau 0) leave the signal as it is. Parameter names (ROS parameters and the
diagnosis' parameter file): :data:`SENSOR_PARAMETERS`. The random part (white noise; typical
levels :data:`TYPICAL_NOISE`) and quantisation are the simulator's ``SensorModel`` and the
generator's ``SensorChain``.

The numba kernels take the artefacts as a flat array (:meth:`SensorArtefacts.to_array`, slots
``SA_*``): :func:`sense`, :func:`unsense`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Mapping

import numpy as np
from numba import njit

from ..exceptions import ParameterError

# typical sensor noise of docs/design/plant_model.md (white, standard deviations at 1 kHz; SI units)
TYPICAL_NOISE = {"x_p": 5e-6, "p1": 2e3, "p2": 2e3, "x_v": 5e-3}

# name -> (attribute, unit, description, low, high, neutral)
SENSOR_PARAMETERS = {
    "pressure_sensor_offset_p1": ("offset_p1", "Pa", "chamber 1 pressure sensor offset: measured = gain p1 + offset",
                                  -1e7, 1e7, 0.0),
    "pressure_sensor_offset_p2": ("offset_p2", "Pa", "chamber 2 pressure sensor offset: measured = gain p2 + offset",
                                  -1e7, 1e7, 0.0),
    "pressure_sensor_gain_p1": ("gain_p1", "", "chamber 1 pressure sensor gain (1: exact)", 0.1, 10.0, 1.0),
    "pressure_sensor_gain_p2": ("gain_p2", "", "chamber 2 pressure sensor gain (1: exact)", 0.1, 10.0, 1.0),
    "position_sensor_lag": ("position_lag", "s", "LVDT time constant tau of 1/(tau s + 1)^order (0: none)", 0.0, 1.0, 0.0),
    "position_sensor_lag_order": ("position_lag_order", "", "order of the LVDT lag: 1 or 2", 1, 2, 1),
    "position_sensor_quadratic": ("position_quadratic", "1/m", "LVDT nonlinearity q: measured = x + q (x - centre)^2",
                                  -1e3, 1e3, 0.0),
    "position_sensor_centre": ("position_centre", "m", "position at which the LVDT nonlinearity is zero (its centre)",
                               -10.0, 10.0, 0.07),
}

# flat array of the artefacts for the numba kernels
SA_OFF_P1, SA_OFF_P2, SA_GAIN_P1, SA_GAIN_P2, SA_LAG, SA_LAG_ORDER, SA_XQ, SA_XC = range(8)
N_SA = 8


@njit(cache=True, error_model="numpy")
def sensed_position(x, q, centre):
    """The LVDT's static nonlinearity ``x + q (x - centre)^2`` [m] of the true position ``x`` [m]
    (scalar or array; ``x`` itself when q = 0).

    Parameters
    ----------
    x : float or numpy.ndarray
        True position [m].
    q : float
        Quadratic coefficient [1/m].
    centre : float
        Centre of the parabola [m].

    Returns
    -------
    float or numpy.ndarray
        Sensed position [m].
    """
    if q == 0.0:
        return x
    d = x - centre
    return x + q * d * d


@njit(cache=True, error_model="numpy")
def position_from_sensed(xm, q, centre):
    """Exact inverse of :func:`sensed_position`: the physical root (the one that tends to ``xm`` as
    q -> 0), ``centre + 2 w / (1 + sqrt(1 + 4 q w))`` with ``w = xm - centre`` (the cancellation-free
    form), exact wherever the reading rises with the position (1 + 2 q (x - centre) > 0); a reading past
    the parabola's apex gives the apex. Scalar or array.

    Parameters
    ----------
    xm : float or numpy.ndarray
        Sensed position [m].
    q : float
        Quadratic coefficient [1/m].
    centre : float
        Centre of the parabola [m].

    Returns
    -------
    float or numpy.ndarray
        True position [m].
    """
    if q == 0.0:
        return xm
    w = xm - centre
    return centre + 2.0 * w / (1.0 + np.sqrt(np.maximum(1.0 + 4.0 * q * w, 0.0)))


@njit(cache=True, error_model="numpy")
def settle_lag(lag_state, x, sa):
    """Start the LVDT lag stages settled at the true position ``x`` [m] (its sensed value).

    Parameters
    ----------
    lag_state : numpy.ndarray
        The lag stages [m], written in place.
    x : float
        True position [m].
    sa : numpy.ndarray
        Sensor artefact array (``SensorArtefacts.to_array()``).
    """
    xs = sensed_position(x, sa[SA_XQ], sa[SA_XC])
    for i in range(lag_state.shape[0]):
        lag_state[i] = xs


@njit(cache=True, error_model="numpy", inline="always")
def sense(x, p1, p2, sa, lag_state, dt, out):
    """The deterministic sensor chain on one sample (true x_p [m], pressures at the sensors [Pa]):
    ``out`` = (H N(x_p), gain_1 p1 + offset_1, gain_2 p2 + offset_2). The lag is the sampled filter
    of :class:`PositionLag` (``order`` stages ``y <- a y + (1 - a) x``, a = exp(-dt/tau)), its stages
    in ``lag_state`` (:func:`settle_lag`).

    Parameters
    ----------
    x : float
        True piston position [m].
    p1, p2 : float
        True pressures at the sensors [Pa].
    sa : numpy.ndarray
        Sensor artefact array (``SensorArtefacts.to_array()``: offsets [Pa], gains [1], lag [s], q [1/m], centre [m]).
    lag_state : numpy.ndarray
        The lag stages [m], updated in place.
    dt : float
        Sample interval [s].
    out : numpy.ndarray
        Output: measured (x_p [m], p1 [Pa], p2 [Pa]).
    """
    xs = sensed_position(x, sa[SA_XQ], sa[SA_XC])
    if sa[SA_LAG] > 0.0:
        a = np.exp(-dt / sa[SA_LAG])
        for i in range(int(sa[SA_LAG_ORDER])):
            lag_state[i] = a * lag_state[i] + (1.0 - a) * xs
            xs = lag_state[i]
    out[0] = xs
    out[1] = sa[SA_GAIN_P1] * p1 + sa[SA_OFF_P1]
    out[2] = sa[SA_GAIN_P2] * p2 + sa[SA_OFF_P2]


@njit(cache=True, error_model="numpy")
def unsense(xm, p1m, p2m, sa, out):
    """What a controller that knows the artefacts ``sa`` undoes on a sample: ``out`` = (N^-1(x_p),
    (p1 - offset_1)/gain_1, (p2 - offset_2)/gain_2); the lag is not undone (no predictor).

    Parameters
    ----------
    xm : float
        Measured piston position [m].
    p1m, p2m : float
        Measured pressures [Pa].
    sa : numpy.ndarray
        Sensor artefact array (``SensorArtefacts.to_array()``).
    out : numpy.ndarray
        Output: corrected (x_p [m], p1 [Pa], p2 [Pa]).
    """
    out[0] = position_from_sensed(xm, sa[SA_XQ], sa[SA_XC])
    out[1] = (p1m - sa[SA_OFF_P1]) / sa[SA_GAIN_P1]
    out[2] = (p2m - sa[SA_OFF_P2]) / sa[SA_GAIN_P2]


def _numeric(v):
    return float(v) if np.ndim(v) == 0 else np.ascontiguousarray(v, dtype=float)


@dataclass(frozen=True)
class SensorArtefacts:
    """Measured p_i = gain_i * true p_i + offset_i [Pa]; measured x_p = H(s) N(true x_p) with
    N(x) = x + q (x - centre)^2 (``position_quadratic`` = q [1/m], ``position_centre`` [m]) and
    H = 1/(tau s + 1)^order (``position_lag`` = tau [s], ``position_lag_order`` 1 or 2)."""

    offset_p1: float = 0.0
    offset_p2: float = 0.0
    gain_p1: float = 1.0
    gain_p2: float = 1.0
    position_lag: float = 0.0
    position_lag_order: int = 1
    position_quadratic: float = 0.0
    position_centre: float = 0.07

    @classmethod
    def from_parameters(cls, values: Mapping) -> "SensorArtefacts":
        """From :data:`SENSOR_PARAMETERS` names (missing ones neutral); one line naming a bad value."""
        kw = {}
        for name, (attr, unit, _, lo, hi, neutral) in SENSOR_PARAMETERS.items():
            v = values.get(name, neutral)
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise ParameterError(f"parameter '{name}' is {v!r}, not a number") from None
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ParameterError(f"parameter '{name}' = {v:g} is out of range; allowed: >= {lo:g} and <= {hi:g} {unit}".rstrip())
            kw[attr] = v
        order = kw["position_lag_order"]
        if order not in (1.0, 2.0):
            raise ParameterError(f"parameter 'position_sensor_lag_order' = {order:g}; allowed: 1 or 2")
        kw["position_lag_order"] = int(order)
        return cls(**kw)

    def is_neutral(self) -> bool:
        """True when no artefact changes a signal (the centre of a zero nonlinearity does not matter)."""
        return self.position_quadratic == 0.0 and replace(self, position_centre=SensorArtefacts.position_centre) == SensorArtefacts()

    def measured_position(self, true):
        """Position the LVDT's static nonlinearity reads [m] for the true position(s) ``true`` [m]
        (scalar or array; the lag is not in it: :class:`PositionLag`)."""
        return sensed_position(_numeric(true), float(self.position_quadratic), float(self.position_centre))

    def true_position(self, measured):
        """Exact inverse of :meth:`measured_position` [m] (scalar or array)."""
        return position_from_sensed(_numeric(measured), float(self.position_quadratic), float(self.position_centre))

    def to_array(self) -> np.ndarray:
        """Flat float64 array for the numba kernels (slots ``SA_*``)."""
        a = np.zeros(N_SA)
        a[SA_OFF_P1], a[SA_OFF_P2], a[SA_GAIN_P1], a[SA_GAIN_P2] = self.offset_p1, self.offset_p2, self.gain_p1, self.gain_p2
        a[SA_LAG], a[SA_LAG_ORDER] = self.position_lag, self.position_lag_order
        a[SA_XQ], a[SA_XC] = self.position_quadratic, self.position_centre
        return a

    def true_pressure(self, measured, channel: str):
        """True chamber pressure [Pa] from the measured one."""
        return (measured - getattr(self, "offset_" + channel)) / getattr(self, "gain_" + channel)

    def measured_pressure(self, true, channel: str):
        """Measured chamber pressure [Pa] from the true one."""
        return getattr(self, "gain_" + channel) * true + getattr(self, "offset_" + channel)

    def with_(self, **changes) -> "SensorArtefacts":
        """A copy with the named fields (SI units, as the fields) replaced."""
        return replace(self, **changes)

    def to_parameters(self) -> dict:
        """Non-neutral artefacts as flat parameter names (for a parameter file)."""
        out = {}
        for ch in ("p1", "p2"):
            if getattr(self, "offset_" + ch) != 0.0:
                out[f"pressure_sensor_offset_{ch}"] = float(getattr(self, "offset_" + ch))
            if getattr(self, "gain_" + ch) != 1.0:
                out[f"pressure_sensor_gain_{ch}"] = float(getattr(self, "gain_" + ch))
        if self.position_lag > 0.0:
            out["position_sensor_lag"] = float(self.position_lag)
            out["position_sensor_lag_order"] = int(self.position_lag_order)
        if self.position_quadratic != 0.0:
            out["position_sensor_quadratic"] = float(self.position_quadratic)
            out["position_sensor_centre"] = float(self.position_centre)
        return out


class PositionLag:
    """The LVDT lag as a sampled filter: ``order`` first-order stages ``y <- a y + (1 - a) x``,
    ``a = exp(-dt/tau)`` (the discretisation the diagnosis inverts, ``diagnose.sensors``).
    Starts settled at the first sample."""

    def __init__(self, tau: float, order: int, dt: float):
        self.a = math.exp(-dt / tau) if tau > 0.0 else 0.0
        self.stages = [math.nan] * (int(order) if tau > 0.0 else 0)

    def __call__(self, x: float) -> float:
        for i, y in enumerate(self.stages):
            self.stages[i] = x = x if math.isnan(y) else self.a * y + (1.0 - self.a) * x
        return x

"""Reference generator: step (optionally pre-filtered) and sine, with analytic
derivatives up to the third (the third-order SMC of chapter 6 needs x_d''').

A reference is a small float array (``REF_*`` slots) so the numba loop and the
nodes evaluate it with the same :func:`reference_eval`.
"""
from __future__ import annotations

import dataclasses

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

REF_KIND, REF_T0, REF_START, REF_AMPLITUDE, REF_FILTER_TAU, REF_OMEGA, REF_PHASE, REF_OFFSET = range(8)
N_REF = 8
KIND_CONSTANT, KIND_STEP, KIND_SINE = 0.0, 1.0, 2.0


@njit(cache=True, error_model="numpy")
def reference_eval(ref, t):
    """(x_d, x_d', x_d'', x_d''') at time t [m, m/s, m/s^2, m/s^3].

    step: start + A * y((t - t0)/T), y the unit step response of 1/(T s + 1)^4
    (so the first three derivatives are continuous); T = 0 gives a raw step.
    sine: offset + A sin(omega (t - t0) + phase) for t >= t0 (held before t0).

    Parameters
    ----------
    ref : numpy.ndarray
        Reference array (``Step``/``Sine``/``Constant`` ``.to_array()``).
    t : float
        Time [s].

    Returns
    -------
    tuple of float
        (x_d [m], x_d' [m/s], x_d'' [m/s^2], x_d''' [m/s^3]).
    """
    kind = ref[REF_KIND]
    if kind == KIND_STEP:
        t0 = ref[REF_T0]
        a = ref[REF_AMPLITUDE]
        if t < t0:
            return ref[REF_START], 0.0, 0.0, 0.0
        T = ref[REF_FILTER_TAU]
        if T <= 0.0:
            return ref[REF_START] + a, 0.0, 0.0, 0.0
        s = (t - t0) / T
        e = math.exp(-s)
        y = 1.0 - e * (1.0 + s + s * s / 2.0 + s * s * s / 6.0)
        y1 = e * s * s * s / 6.0 / T
        y2 = e * (s * s / 2.0 - s * s * s / 6.0) / (T * T)
        y3 = e * (s - s * s + s * s * s / 6.0) / (T * T * T)
        return ref[REF_START] + a * y, a * y1, a * y2, a * y3
    if kind == KIND_SINE:
        tt = max(t - ref[REF_T0], 0.0)
        w = ref[REF_OMEGA]
        a = ref[REF_AMPLITUDE]
        ph = w * tt + ref[REF_PHASE]
        d = 1.0 if t >= ref[REF_T0] else 0.0
        return (ref[REF_OFFSET] + a * math.sin(ph), d * a * w * math.cos(ph),
                -d * a * w * w * math.sin(ph), -d * a * w * w * w * math.cos(ph))
    return ref[REF_START], 0.0, 0.0, 0.0


@dataclass(frozen=True)
class Step:
    """Step from ``start`` to ``start + amplitude`` [m] at ``t0`` [s]; ``filter_time_constant``
    [s] > 0 smooths it through 1/(T s + 1)^4."""

    start: float
    amplitude: float
    t0: float = 0.0
    filter_time_constant: float = 0.0

    def to_array(self) -> np.ndarray:
        """Step as the reference array of the numba loop (``start``, ``amplitude`` [m], ``t0``, filter constant [s])."""
        r = np.zeros(N_REF)
        r[REF_KIND] = KIND_STEP
        r[REF_T0] = self.t0
        r[REF_START] = self.start
        r[REF_AMPLITUDE] = self.amplitude
        r[REF_FILTER_TAU] = self.filter_time_constant
        return r

    def final_value(self) -> float:
        """Position the step settles to, ``start + amplitude`` [m]."""
        return self.start + self.amplitude


@dataclass(frozen=True)
class Sine:
    """``offset + amplitude sin(omega (t - t0) + phase)`` [m], omega in rad/s; before ``t0`` it holds its
    start value (derivatives 0)."""

    amplitude: float
    omega: float
    phase: float = 0.0
    offset: float = 0.0
    t0: float = 0.0

    def starting_at(self, x0: float, t0: float = 0.0) -> "Sine":
        """This sine moved so that it starts at ``x0`` [m] at time ``t0`` [s] (the offset that puts
        ``offset + amplitude sin(phase)`` at ``x0``)."""
        return dataclasses.replace(self, offset=x0 - self.amplitude * math.sin(self.phase), t0=t0)

    def derivatives(self, t) -> np.ndarray:
        """(n, 4): ``x_d`` [m] and its first three time derivatives at ``t`` [s] (from ``t0`` on)."""
        ph = self.omega * (np.asarray(t, float) - self.t0) + self.phase
        a, w = self.amplitude, self.omega
        s, c = np.sin(ph), np.cos(ph)
        return np.column_stack([self.offset + a * s, a * w * c, -a * w * w * s, -a * w * w * w * c])

    def value(self, t) -> np.ndarray:
        """``x_d`` [m] at ``t`` [s] (from ``t0`` on)."""
        return self.derivatives(t)[:, 0]

    def to_array(self) -> np.ndarray:
        """Sine as the reference array of the numba loop (amplitude, offset [m], omega [rad/s], phase [rad], t0 [s])."""
        r = np.zeros(N_REF)
        r[REF_KIND] = KIND_SINE
        r[REF_T0] = self.t0
        r[REF_AMPLITUDE] = self.amplitude
        r[REF_OMEGA] = self.omega
        r[REF_PHASE] = self.phase
        r[REF_OFFSET] = self.offset
        r[REF_START] = self.offset + self.amplitude * math.sin(self.phase)
        return r


@dataclass(frozen=True)
class Constant:
    """Constant position reference.

    Attributes
    ----------
    value : float
        Desired piston position ``x_d`` [m]; its derivatives are 0.
    """

    value: float

    def to_array(self) -> np.ndarray:
        """Constant as the reference array of the numba loop (``value`` [m])."""
        r = np.zeros(N_REF)
        r[REF_KIND] = KIND_CONSTANT
        r[REF_START] = self.value
        return r


def evaluate(reference, t) -> np.ndarray:
    """Vectorised helper: array (len(t), 4) of x_d and its three derivatives.

    Parameters
    ----------
    reference : Step, Sine, Constant or array_like
        The reference, or its array.
    t : float or array_like
        Times [s].

    Returns
    -------
    numpy.ndarray
        (len(t), 4): x_d [m], x_d' [m/s], x_d'' [m/s^2], x_d''' [m/s^3].
    """
    ref = reference.to_array() if hasattr(reference, "to_array") else np.asarray(reference, float)
    t = np.atleast_1d(np.asarray(t, float))
    out = np.empty((t.size, 4))
    for i, ti in enumerate(t):
        out[i] = reference_eval(ref, ti)
    return out


THESIS_STEP_SIZE = 0.02  # m: the thesis' step (7.3.1)
THESIS_SINE = Sine(amplitude=0.02, omega=0.5, phase=math.pi / 4.0)
"""The thesis' sine (7.3.2): 20 mm, 0.5 rad/s, pi/4 phase; place it with :meth:`Sine.starting_at`."""

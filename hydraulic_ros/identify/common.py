"""Shared helpers of the identification experiments (thesis chapters III and V).

- :class:`IdentificationError`: a recording that cannot serve the experiment
  (one-line message; the CLI prints it and exits 2).
- :class:`Estimate`, :class:`IdentResult`: estimates with standard errors, notes,
  the parameter updates for the YAML and a plotting callback.
- :func:`sg_derivative`: noise-robust derivatives by Savitzky-Golay filtering
  (local least-squares polynomial, so the derivative of white sensor noise is
  attenuated by the window while a polynomial signal passes unbiased; the
  thesis used a differentiator plus ``1/(0.4 s + 1)``, which lags).
- :func:`lsq_stderr`: standard errors from the Jacobian of a least-squares fit.
- :func:`constant_runs`: runs of constant valve command.
- LVDT scale of the DTR-451 (14 V over 0.1524 m) for the thesis' gain ``K``.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.signal import savgol_filter

from ..exceptions import IdentificationError  # noqa: F401 - re-exported

# DTR-451 piston LVDT: -7..+7 V over the 0.1524 m stroke (docs/design/errata.md:
# the thesis' K is piston-LVDT volts per valve volt).
LVDT_VOLTS_PER_METRE = 14.0 / 0.1524


@dataclass
class Estimate:
    """One identified quantity: value, standard error (nan if unknown), unit, how it was obtained.

    ``interval``: (low, high) 95 % interval where the experiment gives one. ``status``
    ``"unidentified"``: the recordings do not determine it; ``value`` is then nan and
    ``reason``/``experiment`` say why and what would determine it."""

    name: str
    value: float
    stderr: float = float("nan")
    unit: str = ""
    note: str = ""
    interval: tuple | None = None
    status: str = "identified"
    reason: str = ""
    experiment: str = ""

    @property
    def identified(self) -> bool:
        """True when the recordings determine the quantity (``status == "identified"``)."""
        return self.status == "identified"

    def text(self) -> str:
        """One report line: ``name = value unit`` with its standard error or 95 % interval, or why it is unidentified."""
        unit = f" {self.unit}" if self.unit else ""
        if not self.identified:
            exp = f"; would be determined by: {self.experiment}" if self.experiment else ""
            return f"{self.name} = unidentified ({self.reason}{exp})"
        se = f" +- {self.stderr:.3g}" if np.isfinite(self.stderr) else ""
        if self.interval is not None:
            se = f", 95 % interval {self.interval[0]:.4g} .. {self.interval[1]:.4g}"
        note = f"  ({self.note})" if self.note else ""
        return f"{self.name} = {self.value:.6g}{unit}{se}{note}"


@dataclass
class IdentResult:
    """Outcome of one experiment.

    ``estimates``: name -> :class:`Estimate` (YAML names for model parameters,
    plus ``bandwidth_hz``/``stiction_N`` style extras); ``updates``: parameter
    name -> value written into the YAML; ``notes``: lines for the report;
    ``details``: JSON-able extra data; ``plot(fig)`` draws the fit on a figure of ``figsize`` inches.
    """

    experiment: str
    estimates: dict = field(default_factory=dict)
    updates: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    details: dict = field(default_factory=dict)
    plot: Callable | None = None
    figsize: tuple = (8.0, 6.0)

    def add(self, name, value, stderr=float("nan"), unit="", note="", update=False, interval=None):
        """Record an estimate.

        Parameters
        ----------
        name : str
            Quantity name (the YAML name for a model parameter).
        value : float
            Estimate, in ``unit``.
        stderr : float, optional
            Standard error, in ``unit`` (nan: unknown).
        unit : str, optional
            SI unit text, e.g. ``"N s/m"``.
        note : str, optional
            How it was obtained, for the report.
        update : bool, optional
            Also write it into the parameter file's updates.
        interval : tuple of float, optional
            (low, high) 95 % interval, in ``unit``.

        Returns
        -------
        Estimate
            The stored estimate.
        """
        iv = None if interval is None else (float(interval[0]), float(interval[1]))
        self.estimates[name] = Estimate(name, float(value), float(stderr), unit, note, interval=iv)
        if update:
            self.updates[name] = float(value)
        return self.estimates[name]

    def add_unidentified(self, name, unit, reason, experiment):
        """A parameter the recordings do not determine: no value, the reason and the experiment that would."""
        self.estimates[name] = Estimate(name, float("nan"), float("nan"), unit, status="unidentified",
                                        reason=reason, experiment=experiment)
        self.updates.pop(name, None)
        return self.estimates[name]

    def summary(self) -> str:
        """The report: the experiment, one line per estimate (values with units), then the notes."""
        lines = [f"{self.experiment}:"]
        lines += ["  " + e.text() for e in self.estimates.values()]
        lines += ["  note: " + n for n in self.notes]
        return "\n".join(lines)

    def to_json(self) -> dict:
        """JSON-able result: values by name in SI units (None: unidentified), ``stderr``, ``interval_95``
        and ``status`` where they apply, ``experiment``, ``notes`` and ``details``.
        """
        d = {name: (e.value if e.identified else None) for name, e in self.estimates.items()}
        d["stderr"] = {name: (e.stderr if np.isfinite(e.stderr) else None) for name, e in self.estimates.items()}
        has_iv = any(e.interval is not None for e in self.estimates.values())
        if has_iv:
            d["interval_95"] = {name: list(e.interval) for name, e in self.estimates.items() if e.interval is not None}
        if has_iv or any(not e.identified for e in self.estimates.values()):
            d["status"] = {name: e.status for name, e in self.estimates.items()}
            d["unidentified"] = {name: {"reason": e.reason, "experiment": e.experiment}
                                 for name, e in self.estimates.items() if not e.identified}
        d["experiment"] = self.experiment
        d["notes"] = list(self.notes)
        if self.details:
            d["details"] = self.details
        return d


class Progress:
    """Progress lines on stderr, only once a fit has run longer than ``after`` s (at most every ``every`` s)."""

    def __init__(self, label: str, after: float = 2.0, every: float = 1.0, stream=None):
        self.label, self.after, self.every = label, after, every
        self.t0 = time.monotonic()
        self.last = -1e9
        self.stream = stream

    def __call__(self, message: str) -> None:
        now = time.monotonic()
        if now - self.t0 >= self.after and now - self.last >= self.every:
            self.last = now
            print(f"{self.label}: {message} ({now - self.t0:.1f} s)", file=self.stream or sys.stderr, flush=True)


def odd_window(n: int, at_least: int = 5, at_most: int | None = None) -> int:
    """An odd filter window length in samples.

    Parameters
    ----------
    n : int
        Wanted length [samples].
    at_least : int, optional
        Smallest length [samples].
    at_most : int, optional
        Largest length [samples] (rounded down to odd); None: no limit.

    Returns
    -------
    int
        ``n`` clipped to the limits, made odd (rounded up, or down at ``at_most``).
    """
    n = max(int(n), at_least)
    if at_most is not None:
        n = min(n, at_most if at_most % 2 else at_most - 1)
    return n if n % 2 else n + 1


def sg_derivative(y, dt: float, window_s: float = 0.05, order: int = 1, polyorder: int = 3) -> np.ndarray:
    """``order``-th derivative of ``y`` by a Savitzky-Golay filter over ``window_s`` seconds.

    Savitzky-Golay = local least-squares polynomial fit: unbiased for signals
    that are locally polynomial, and the white-noise gain of the first
    derivative falls as ``window^-1.5`` (no phase lag, unlike a low-pass
    filtered difference).

    Parameters
    ----------
    y : array_like
        Signal, sampled every ``dt``.
    dt : float
        Sample interval [s].
    window_s : float, optional
        Filter window [s].
    order : int, optional
        Derivative order.
    polyorder : int, optional
        Degree of the local polynomial.

    Returns
    -------
    numpy.ndarray
        The derivative [unit of y / s^order].
    """
    y = np.asarray(y, dtype=float)
    w = odd_window(round(window_s / dt), at_least=polyorder + 2, at_most=y.size)
    if w <= polyorder:
        raise IdentificationError(f"too few samples ({y.size}) for a derivative window of {window_s:g} s")
    return savgol_filter(y, w, polyorder, deriv=order, delta=dt, mode="interp")


def sg_smooth(y, dt: float, window_s: float = 0.05, polyorder: int = 3) -> np.ndarray:
    """Savitzky-Golay smoothing of ``y`` over ``window_s`` seconds.

    Parameters
    ----------
    y : array_like
        Signal, sampled every ``dt``.
    dt : float
        Sample interval [s].
    window_s : float, optional
        Filter window [s].
    polyorder : int, optional
        Degree of the local polynomial.

    Returns
    -------
    numpy.ndarray
        The smoothed signal [unit of y].
    """
    y = np.asarray(y, dtype=float)
    w = odd_window(round(window_s / dt), at_least=polyorder + 2, at_most=y.size)
    return savgol_filter(y, w, polyorder, mode="interp")


def noise_std(y) -> float:
    """White-noise standard deviation of ``y`` from its third differences (signal-insensitive).

    Parameters
    ----------
    y : array_like
        Signal.

    Returns
    -------
    float
        Noise std [unit of y] (0 for fewer than 6 samples).
    """
    d = np.diff(np.asarray(y, dtype=float), 3)
    if d.size < 3:
        return 0.0
    mad = np.median(np.abs(d - np.median(d)))
    return float(1.4826 * mad / np.sqrt(20.0))  # var of 3rd difference of white noise = 20 sigma^2


def lsq_stderr(sol, n_params: int | None = None) -> np.ndarray:
    """Standard errors of a ``scipy.optimize.least_squares`` solution: ``sqrt(diag(s^2 (J^T J)^-1))``,
    ``s^2 = SSR/(n - p)``. Parameters at an active bound get their unconstrained error.

    Parameters
    ----------
    sol : scipy.optimize.OptimizeResult
        Result of ``least_squares`` (``jac``, ``fun``).
    n_params : int, optional
        Number of parameters (default: the Jacobian's columns).

    Returns
    -------
    numpy.ndarray
        Standard errors, in the units of the fitted variables.
    """
    J = np.atleast_2d(sol.jac)
    n, p = J.shape
    p = n_params or p
    dof = max(n - p, 1)
    s2 = 2.0 * sol.cost / dof
    try:
        cov = np.linalg.pinv(J.T @ J) * s2
    except np.linalg.LinAlgError:
        return np.full(p, np.nan)
    return np.sqrt(np.clip(np.diag(cov), 0.0, None))


def linear_lsq(X, Y):
    """Ordinary least squares ``X a = Y``: (a, standard errors, residual rms).

    Parameters
    ----------
    X : array_like
        (n, p) design matrix.
    Y : array_like
        (n,) observations.

    Returns
    -------
    tuple
        (coefficients (p,), standard errors (p,), residual RMS [unit of Y]).
    """
    X = np.atleast_2d(np.asarray(X, float))
    Y = np.asarray(Y, float)
    a, *_ = np.linalg.lstsq(X, Y, rcond=None)
    r = Y - X @ a
    dof = max(Y.size - X.shape[1], 1)
    s2 = float(r @ r) / dof
    cov = np.linalg.pinv(X.T @ X) * s2
    return a, np.sqrt(np.clip(np.diag(cov), 0, None)), float(np.sqrt(np.mean(r * r)))


def constant_runs(u, min_len: int, tol: float = 1e-6):
    """``[(i0, i1), ...]`` half-open index runs where ``u`` stays within ``tol`` of the run's first value.

    Parameters
    ----------
    u : array_like
        Signal, e.g. the valve command [V].
    min_len : int
        Shortest run kept [samples].
    tol : float, optional
        Allowed deviation from the run's first value [unit of u].

    Returns
    -------
    list of tuple of int
        (i0, i1) per run.
    """
    u = np.asarray(u, float)
    runs = []
    i0 = 0
    n = u.size
    for i in range(1, n + 1):
        if i == n or abs(u[i] - u[i0]) > tol:
            if i - i0 >= min_len:
                runs.append((i0, i))
            i0 = i
    return runs


def driving_force(rec, params) -> np.ndarray:
    """``p1 A1 - p2 A2 - m g`` (eq. 5.4 / 5.17), N: the friction at zero acceleration.

    Parameters
    ----------
    rec : Recording
        Recording with ``p1``, ``p2`` [Pa].
    params : PlantParameters
        Areas [m^2], mass [kg], gravity [m/s^2].

    Returns
    -------
    numpy.ndarray
        Driving force per sample [N].
    """
    return rec.p1 * params.area_1 - rec.p2 * params.area_2 - params["mass"] * params["gravity"]


def require_duration(rec, seconds: float, experiment: str) -> None:
    """Refuse a recording shorter than an experiment needs.

    Parameters
    ----------
    rec : Recording
        The recording.
    seconds : float
        Shortest usable duration [s].
    experiment : str
        Experiment name for the message.

    Raises
    ------
    IdentificationError
        If ``rec.duration`` is shorter than ``seconds`` (one line naming the file and both durations).
    """
    if rec.duration < seconds:
        raise IdentificationError(
            f"recording {rec.source or '(in memory)'} is too short for {experiment}: "
            f"{rec.duration:.3g} s, need at least {seconds:g} s")

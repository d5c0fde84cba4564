"""Least-squares fits of model parameters to the balance residuals, and held-out scores.

A fit adjusts a list of :class:`Param` (plant parameters, sensor artefacts, an added mass)
to minimise the noise-normalised residuals of the subsystems they touch on one span
(:func:`levenberg_marquardt`, bounded, soft-L1 loss so that the few samples a burst mask
misses do not steer it). Calibration parameters are fitted on a log scale
(a factor of 3 either way at most); effect parameters in their own units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .model import BalanceModel
from .sensors import SensorArtefacts

LOSS_SCALE = 3.0  # soft-L1 loss: residuals beyond 3 sigma count less than quadratically


@dataclass(frozen=True)
class Param:
    """One fitted quantity. ``target`` is ``plant:NAME`` (a PlantParameters name), ``art:FIELD``
    (a SensorArtefacts field), ``payload`` (kg added to the piston's mass) or ``term:J`` (coefficient
    J of a proposal's term: :func:`fit`'s ``term_model``)."""

    name: str
    target: str
    unit: str
    low: float
    high: float
    scale: float
    log: bool = False  # fitted as log(value / start): a positive, multiplicative quantity
    grid: tuple = ()  # start values tried before the local fit
    neutral: float = 0.0  # the value at which the effect is absent
    prior: tuple = ()  # (centre, sd of log(value/centre)): a weak pull towards a nominal value
    couple: tuple = ()  # (plant NAME, factor): while NAME itself is not fitted, it moves by -factor times this
    # parameter's change (an effect that would shift a calibrated level, e.g. seal friction growing with the
    # pressures, keeps the level at the typical pressures where it was calibrated)


def with_values(params, changes: dict):
    """``params`` with ``changes`` (PlantParameters names), each checked against its range (one-line
    ParameterError). Unlike ``PlantParameters.replace`` it does not re-run the set-wide checks
    (geometry, friction passivity notice): a fit changes friction, stiffness and extension values
    thousands of times, never the geometry."""
    from ..model.parameters import SPEC_BY_NAME, ParameterError, PlantParameters

    for k, v in changes.items():
        spec = SPEC_BY_NAME[k]
        bad_low = v <= spec.low if spec.low_open else v < spec.low
        if not math.isfinite(v) or bad_low or v > spec.high:
            raise ParameterError(f"parameter '{k}' = {v:g} is out of range; allowed: {spec.range_text()}")
    return PlantParameters({**params.values, **{k: float(v) for k, v in changes.items()}})


def apply_values(params, art: SensorArtefacts, values: dict, base_mass: float):
    """(PlantParameters, SensorArtefacts) with ``values`` ({Param: value}) set."""
    plant, arts = {}, {}
    fitted = {prm.target for prm in values}
    for prm, v in values.items():
        kind, _, key = prm.target.partition(":")
        if prm.couple and f"plant:{prm.couple[0]}" not in fitted:
            name, factor = prm.couple
            plant[name] = params[name] - factor * (float(v) - params[key])
        if kind == "plant":
            plant[key] = float(v)
        elif kind == "art":
            arts[key] = float(v) if key != "position_lag_order" else int(v)
        elif kind == "payload":
            plant["mass"] = base_mass + float(v)
        elif kind == "term":  # a proposal term's coefficient: it changes the model (fit's term_model), no parameter
            continue
        else:  # pragma: no cover - a catalogue bug
            raise ValueError(f"unknown parameter target {prm.target!r}")
    return (with_values(params, plant) if plant else params), (art.with_(**arts) if arts else art)


def current_value(params, art, prm: Param, base_mass: float) -> float:
    """The present value of ``prm`` in the model (plant parameter, sensor artefact or payload mass
    [kg] above ``base_mass``), in the parameter's unit."""
    kind, _, key = prm.target.partition(":")
    if kind == "plant":
        return float(params[key])
    if kind == "art":
        return float(getattr(art, key))
    if kind == "term":
        return 0.0  # a proposal's term starts absent
    return float(params["mass"] - base_mass)


def residual_vector(model: BalanceModel, res: dict, art: SensorArtefacts, params) -> np.ndarray:
    """Whitened residuals of the channels in ``res``, concatenated (left-out samples dropped): each
    channel's residual through its noise model's innovations filter (:mod:`.noise`), unit variance
    where it is noise (generalised least squares)."""
    parts = []
    for c, r in res.items():
        nz = model.force_noise(art, params) if c == "force" else model.noise[c]
        x = nz.innovations(np.asarray(r)).ravel()
        parts.append(x[np.isfinite(x)])
    return np.concatenate(parts) if parts else np.zeros(0)


@dataclass
class FitResult:
    """A balance fit: the fitted model (``params``, ``art``), each free :class:`Param`'s value and 95 %
    interval (``values``, ``ci95``), half the loss summed over the span (``cost``, dimensionless after
    whitening) and the residual evaluations it took (``nfev``)."""
    params: object
    art: SensorArtefacts
    values: dict  # Param -> value
    cost: float  # 0.5 * sum of the loss over the fit span
    ci95: dict = field(default_factory=dict)  # Param -> (lo, hi)
    nfev: int = 0


def fit(model: BalanceModel, params, art: SensorArtefacts, free, subsystems, span: str = "fit",
        start=None, max_iter: int = 6, base_mass: float | None = None, term_model=None) -> FitResult:
    """Fit ``free`` (list of :class:`Param`) on ``span`` to the residuals of ``subsystems``.

    ``term_model``: ``term_model(c) -> BalanceModel``, the model with a proposal's term of
    coefficients ``c`` (an extra force, a corrected position), ``c[j]`` the ``free`` parameter with
    target ``term:j`` (the term fitted jointly with the calibration)."""
    base_mass = params["mass"] if base_mass is None else base_mass
    free = list(free)
    terms = [(int(p.target.partition(":")[2]), p) for p in free if p.target.startswith("term:")]

    def model_of(vals):
        if term_model is None or not terms:
            return model
        c = np.zeros(max(j for j, _ in terms) + 1)
        for j, p in terms:
            c[j] = vals[p]
        return term_model(c)

    x_start = [current_value(params, art, p, base_mass) if start is None or start[i] is None else float(start[i])
               for i, p in enumerate(free)]
    ref = [max(abs(v), 1e-300) for v in x_start]

    def to_values(z):
        vals = {}
        for p, zi, v0, r0 in zip(free, z, x_start, ref):
            vals[p] = min(max(r0 * math.exp(zi) if p.log else v0 + zi * p.scale, p.low), p.high)
        return vals

    lo, hi, z0 = [], [], []
    for p, v0, r0 in zip(free, x_start, ref):
        if p.log:
            lo.append(math.log(max(p.low, 1e-300) / r0))
            hi.append(math.log(p.high / r0))
        else:
            lo.append((p.low - v0) / p.scale)
            hi.append((p.high - v0) / p.scale)
        z0.append(min(max(0.0, lo[-1] + 1e-9), hi[-1] - 1e-9))

    priors = [(i, p.prior) for i, p in enumerate(free) if p.prior]

    def fun(z):
        vals = to_values(z)
        pri = np.array([math.log(vals[free[i]] / c) / sd for i, (c, sd) in priors])
        try:
            pp, aa = apply_values(params, art, vals, base_mass)
            res = model_of(vals).residuals(pp, aa, span, subsystems)
        except Exception:  # an invalid parameter set (validation) or a failed replay: very bad
            return np.full(n_res + len(priors), 1e3)
        v = residual_vector(model, res, aa, pp)
        if v.size != n_res or not np.all(np.isfinite(v)):
            return np.full(n_res + len(priors), 1e3)
        return np.concatenate([v, pri]) if priors else v

    n_res = residual_vector(model, model.residuals(params, art, span, subsystems), art, params).size
    if not free:
        r = fun(np.zeros(0))
        return FitResult(params, art, {}, float(_soft_l1(r).sum()), nfev=1)
    z, cost, J, nfev = levenberg_marquardt(fun, np.asarray(z0), np.asarray(lo), np.asarray(hi), max_iter)
    vals = to_values(z)
    pp, aa = apply_values(params, art, vals, base_mass)
    ci = _intervals(J, fun(z), free, vals)
    return FitResult(pp, aa, vals, cost, ci, nfev + 2)


def levenberg_marquardt(fun, z0, lo, hi, max_iter: int, step: float = 1e-4):
    """Bounded Levenberg-Marquardt on a robust (soft-L1, iteratively reweighted) cost with a
    forward-difference Jacobian: at most ``max_iter`` Jacobians (n evaluations each) plus the trial
    steps. Returns (z, cost, weighted Jacobian, evaluations)."""
    z = np.clip(np.asarray(z0, float), lo, hi)
    r = fun(z)
    nfev = 1
    cost = float(_soft_l1(r).sum())
    lam = 1e-3
    J = None
    for _ in range(max_iter):
        w = 1.0 / np.sqrt(np.sqrt(1.0 + (r / LOSS_SCALE) ** 2))  # sqrt of the IRLS weight of soft-L1
        J = np.empty((r.size, z.size))
        for i in range(z.size):
            h = step if z[i] + step <= hi[i] else -step
            zi = z.copy()
            zi[i] += h
            J[:, i] = (fun(zi) - r) / h
        nfev += z.size
        Jw = J * w[:, None]
        rw = r * w
        A = Jw.T @ Jw
        g = Jw.T @ rw
        improved = False
        for _try in range(4):
            d = -np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), g)
            zn = np.clip(z + d, lo, hi)
            rn = fun(zn)
            nfev += 1
            cn = float(_soft_l1(rn).sum())
            if cn < cost:
                small = cost - cn < 1e-6 * cost
                z, r, cost = zn, rn, cn
                lam = max(lam / 10.0, 1e-7)
                improved = True
                break
            lam *= 10.0
        if not improved or small:
            break
    return z, cost, (J if J is not None else np.zeros((r.size, z.size))), nfev


def _soft_l1(r):
    z = (r / LOSS_SCALE) ** 2
    return LOSS_SCALE ** 2 * 2.0 * (np.sqrt(1.0 + z) - 1.0) * 0.5


def _intervals(J, r, free, vals) -> dict:
    """95 % intervals from the Gauss-Newton covariance, inflated by the residual's excess
    over unit variance (normalised residuals)."""
    try:
        cov = np.linalg.pinv(J.T @ J)
    except np.linalg.LinAlgError:  # pragma: no cover
        return {}
    s2 = max(float(np.mean(r ** 2)), 1.0)
    out = {}
    for i, p in enumerate(free):
        sd = min(math.sqrt(max(cov[i, i] * s2, 0.0)), 50.0)  # an unidentified parameter: a huge interval
        v = vals[p]
        if p.log:
            out[p] = (v * math.exp(-1.96 * sd), v * math.exp(1.96 * sd))
        else:
            out[p] = (v - 1.96 * sd * p.scale, v + 1.96 * sd * p.scale)
    return out


# ----------------------------------------------------------------------------- profiled fits

class CalibrationProjection:
    """The calibration parameters' effect on the residuals, linearised at the baseline: a candidate's
    residual with the calibration re-fitted is approximated by its residual with the baseline
    calibration, projected off the calibration Jacobian (variable projection). A candidate then
    costs one residual evaluation per trial instead of one per calibration parameter more."""

    def __init__(self, model: BalanceModel, params, art, cal_free, subsystems, base_mass, step: float = 1e-3):
        self.free = list(cal_free)
        self.subsystems = tuple(subsystems)
        self.base_mass = base_mass
        self.params, self.art = params, art
        r0 = residual_vector(model, model.residuals(params, art, "fit", subsystems), art, params)
        cols = []
        for p in self.free:
            v0 = current_value(params, art, p, base_mass)
            pp, aa = apply_values(params, art, {p: v0 * math.exp(step)}, base_mass)
            r1 = residual_vector(model, model.residuals(pp, aa, "fit", subsystems), aa, pp)
            cols.append((r1 - r0) / step)
        self.J = np.stack(cols, axis=1) if cols else np.zeros((r0.size, 0))
        self.Q, self.R = np.linalg.qr(self.J) if cols else (np.zeros((r0.size, 0)), np.zeros((0, 0)))
        self.evaluations = 1 + len(cols)

    def project(self, r):
        """``r`` with its component in the calibration's column space removed (``r - Q Q^T r``)."""
        return r - self.Q @ (self.Q.T @ r)

    def step(self, r) -> dict:
        """Calibration change (Param -> new value) that the linearisation says removes most of ``r``."""
        if not self.free:
            return {}
        dz = -np.linalg.solve(self.R, self.Q.T @ r)
        out = {}
        for p, d in zip(self.free, dz):
            v0 = current_value(self.params, self.art, p, self.base_mass)
            out[p] = float(np.clip(v0 * math.exp(float(np.clip(d, -1.0, 1.0))), p.low, p.high))
        return out


def fit_profiled(model: BalanceModel, params, art, free, subsystems, projection: CalibrationProjection,
                 start, base_mass: float, max_iter: int = 4) -> FitResult:
    """Fit the effect parameters ``free`` with the calibration profiled out linearly (``projection``);
    returns the effect values with the calibration step applied."""
    free = list(free)
    x_start = [float(s) for s in start]

    def to_values(z):
        return {p: min(max(x0 * math.exp(zi) if p.log else x0 + zi * p.scale, p.low), p.high)
                for p, zi, x0 in zip(free, z, x_start)}

    lo = np.array([math.log(p.low / x0) if p.log else (p.low - x0) / p.scale for p, x0 in zip(free, x_start)])
    hi = np.array([math.log(p.high / x0) if p.log else (p.high - x0) / p.scale for p, x0 in zip(free, x_start)])
    z0 = np.clip(np.zeros(len(free)), lo + 1e-9, hi - 1e-9)
    n_res = projection.J.shape[0]
    last = {}

    def raw(z):
        try:
            pp, aa = apply_values(params, art, to_values(z), base_mass)
            v = residual_vector(model, model.residuals(pp, aa, "fit", subsystems), aa, pp)
        except Exception:  # an invalid parameter set: very bad
            return None
        if v.size != n_res or not np.all(np.isfinite(v)):
            return None
        return v

    def fun(z):
        v = raw(z)
        if v is None:
            return np.full(n_res, 1e3)
        last["r"] = v
        return projection.project(v)

    z, cost, J, nfev = levenberg_marquardt(fun, z0, lo, hi, max_iter)
    vals = to_values(z)
    r = raw(z)
    if r is not None:
        vals.update(projection.step(r))
    pp, aa = apply_values(params, art, vals, base_mass)
    return FitResult(pp, aa, vals, cost, _intervals(J, projection.project(r) if r is not None else np.zeros(1), free,
                                                    to_values(z)), nfev + 1)

"""A proposed term when the catalogue has nothing: what is left in a balance, regressed sparsely on
a library of physically meaningful terms (a hypothesis, never the verdict).

Before the verdict says ``unexplained``, the residual the best model leaves on the **fit span** is
regressed, balance by balance, on the terms of :data:`LIBRARY`; each term carries a unit and a
sentence in plain words. A term enters its balance's model linearly:

- **flows** (``hydraulic``): an extra flow into chamber 1 and/or 2, ``coefficient * basis`` m^3/s; its
  effect on the windowed pressure replay comes from the replay's own sensitivities
  (:meth:`.model.BalanceModel.hydraulic_flow_response`);
- **forces** (``force``): an extra force on the piston, ``coefficient * basis`` N; the lightly damped
  modes enter the force-balance residual directly, the static forces (velocity, position, pressure,
  periodic terms) are put in the model and fitted jointly with the friction calibration
  (:func:`joint_fit`);
- **position sensor** (``sensor``): the LVDT reads ``x + coefficient * basis(x)``; both balances are
  replayed on the corrected position, the coefficient fitted jointly with both balances' calibration
  (:func:`joint_fit`);
- **spool** (``valve``): the spool reads ``coefficient * basis`` V more than the valve model.

The regression's columns have the calibration directions projected out (a term the recalibration
can mimic is no proposal). The selection is sparse: forward selection of at most :data:`MAX_TERMS`
terms per balance, each kept only when it lowers the fit span's whitened chi-square by at least
``SIGNIFICANT_GAIN``; a joint term is kept on the same gain with the calibration re-fitted. A kept term
is then judged on the **validation span** with the values of the fit span (held-out chi-square gain,
NRMSE before and after). The best one or two terms over all balances with a significant held-out gain
are the proposal.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.signal import savgol_filter

from .channels import channels_of
from .fitting import CalibrationProjection, residual_vector
from .result import Proposal
from .thresholds import SIGNIFICANT_GAIN

MAX_TERMS = 2  # terms per balance in the sparse regression, and terms in the proposal
MOVING = 2e-3  # m/s: a term that acts while sliding (sign of the velocity) is 0 below this speed
MODE_FREQUENCIES = tuple(float(f) for f in range(10, 101, 2))  # Hz scanned for a lightly damped mode
MODE_DAMPING = (0.005, 0.02, 0.05)  # damping ratios scanned
POSITION_PERIODS = (0.005, 0.01, 0.02, 0.04)  # m: periods of a force periodic in position
SENSOR_ITERATIONS = 3  # fixed-point steps from the measured to the true position under a sensor term
# (x = x_meas - c basis(x): a 2 mm cubic error 30 mm from mid-stroke changes its own basis by 20 %;
# after three steps the change left is (2 mm * 3 / 30 mm)^3 of it)


@dataclass(frozen=True)
class Term:
    """One library term.

    Attributes
    ----------
    name : str
        Identifier.
    balance : str
        ``hydraulic``, ``force``, ``sensor`` or ``valve``.
    words : str
        The term in plain words.
    unit : str
        The coefficient's unit.
    basis : callable
        ``basis(signals) -> array`` (per sample; ``hydraulic``: n x 2 flows into chambers 1 and 2 per
        unit coefficient, m^3/s; ``force``: N; ``sensor``: m; ``valve``: V). Two columns (n x 2 for
        a force or spool term) are a pair fitted together (sine and cosine); the coefficient
        reported is their amplitude.
    joint : bool
        A static force term (in position, velocity, pressures) or a position-sensor term: fitted jointly
        with its balances' calibration from the nominal values, as a change of the model
        (:func:`joint_fit`); a force term with a constant force beside it (a spring's rest position)
        unless ``constant`` is the term itself.
    """

    name: str
    balance: str
    words: str
    unit: str
    basis: Callable
    joint: bool = False
    constant: bool = False  # the term is the constant force itself (no second constant beside it)


def _sgn_moving(v):
    return np.where(np.abs(v) > MOVING, np.sign(v), 0.0)


def _flows(a1=None, a2=None):
    def basis(s):
        z = np.zeros_like(s["p1"])
        return np.stack([a1(s) if a1 else z, a2(s) if a2 else z], axis=1)
    return basis


def _mode_basis(f, zeta):
    """The force a load on a compliant coupling at ``f`` Hz (damping ratio ``zeta``) adds per kg of load:
    ``(1 - H(s)) a_p`` with ``H = w^2 / (s^2 + 2 zeta w s + w^2)`` (the load lags the piston through the
    coupling), ``a_p`` the piston's acceleration from its position with a short smoother so that the
    ring after a breakaway is kept."""
    from scipy.signal import bilinear, lfilter

    def basis(s):
        w = 2.0 * math.pi * f
        b, a = bilinear([1.0, 2.0 * zeta * w, 0.0], [1.0, 2.0 * zeta * w, w * w], fs=1.0 / s["dt"])
        return lfilter(b, a, s["a_fast"])
    return basis


def _library() -> tuple:
    t = []
    t += [
        Term("leak_1_to_tank", "hydraulic", "a flow out of chamber 1 to tank proportional to p1", "m^3/(s Pa)",
             _flows(lambda s: -(s["p1"] - s["pt"]))),
        Term("leak_2_to_tank", "hydraulic", "a flow out of chamber 2 to tank proportional to p2", "m^3/(s Pa)",
             _flows(None, lambda s: -(s["p2"] - s["pt"]))),
        Term("leak_supply_to_1", "hydraulic", "a flow into chamber 1 from supply proportional to Ps - p1", "m^3/(s Pa)",
             _flows(lambda s: s["ps"] - s["p1"])),
        Term("leak_supply_to_2", "hydraulic", "a flow into chamber 2 from supply proportional to Ps - p2", "m^3/(s Pa)",
             _flows(None, lambda s: s["ps"] - s["p2"])),
        Term("leak_1_to_2", "hydraulic", "a flow from chamber 1 to chamber 2 proportional to p1 - p2", "m^3/(s Pa)",
             _flows(lambda s: -(s["p1"] - s["p2"]), lambda s: s["p1"] - s["p2"])),
        Term("leak_1_to_2_sqrt", "hydraulic", "a flow from chamber 1 to chamber 2 proportional to the square root "
             "of p1 - p2", "m^3/(s sqrt(Pa))",
             _flows(lambda s: -np.sign(s["dp"]) * np.sqrt(np.abs(s["dp"])),
                    lambda s: np.sign(s["dp"]) * np.sqrt(np.abs(s["dp"])))),
        Term("valve_flow_1", "hydraulic", "chamber 1's valve flow larger than the model's in proportion", "",
             _flows(lambda s: s["q1"])),
        Term("valve_flow_2", "hydraulic", "chamber 2's valve flow larger than the model's in proportion", "",
             _flows(None, lambda s: -s["q2"])),
        Term("spool_flow", "hydraulic", "a flow into chamber 1 and out of chamber 2 proportional to the spool "
             "opening", "m^3/(s V)", _flows(lambda s: s["x_v"], lambda s: -s["x_v"])),
        Term("spool_sign_flow", "hydraulic", "a flow into chamber 1 and out of chamber 2 with the sign of the "
             "spool", "m^3/s", _flows(lambda s: np.sign(s["x_v"]), lambda s: -np.sign(s["x_v"]))),
        Term("constant_flow", "hydraulic", "a constant flow into chamber 1 and out of chamber 2", "m^3/s",
             _flows(lambda s: np.ones_like(s["p1"]), lambda s: -np.ones_like(s["p1"]))),
        Term("area_1", "hydraulic", "chamber 1's effective piston area larger (a flow out of it proportional to the "
             "velocity)", "m^2", _flows(lambda s: -s["v"])),
        Term("area_2", "hydraulic", "chamber 2's effective piston area larger (a flow into it proportional to the "
             "velocity)", "m^2", _flows(None, lambda s: s["v"])),
    ]
    static = [  # static force terms: fitted jointly with the calibration (Term.joint)
        Term("force_constant", "force", "a constant force on the piston (+: towards larger x_p)", "N",
             lambda s: np.ones_like(s["v"]), constant=True),
        Term("force_velocity_squared", "force", "a friction force proportional to the velocity squared "
             "(quadratic damping)", "N s^2/m^2", lambda s: s["v"] * np.abs(s["v"])),
        Term("force_velocity_cubed", "force", "a friction force proportional to the velocity cubed", "N s^3/m^3",
             lambda s: s["v"] ** 3),
        Term("force_position", "force", "a force growing linearly with the position (a spring)", "N/m",
             lambda s: s["x"] - s["x_mid"]),
        Term("force_position_squared", "force", "a force growing with the square of the position from mid-stroke",
             "N/m^2", lambda s: (s["x"] - s["x_mid"]) ** 2),
        Term("force_position_cubed", "force", "a force growing with the cube of the position from mid-stroke",
             "N/m^3", lambda s: (s["x"] - s["x_mid"]) ** 3),
        Term("force_acceleration", "force", "a force proportional to the acceleration (an unmodelled mass)", "kg",
             lambda s: s["a"]),
        Term("friction_pressure", "force", "a friction force against the motion proportional to p1 + p2 "
             "(seals pressed by the pressure)", "N/Pa", lambda s: _sgn_moving(s["v"]) * (s["p1"] + s["p2"])),
        Term("friction_p1", "force", "a friction force against the motion proportional to p1", "N/Pa",
             lambda s: _sgn_moving(s["v"]) * s["p1"]),
        Term("friction_p2", "force", "a friction force against the motion proportional to p2", "N/Pa",
             lambda s: _sgn_moving(s["v"]) * s["p2"]),
        Term("friction_position", "force", "a friction force against the motion growing with the position",
             "N/m", lambda s: _sgn_moving(s["v"]) * (s["x"] - s["x_mid"])),
    ]
    for lam in POSITION_PERIODS:
        static.append(Term(f"force_periodic_{lam * 1e3:g}mm", "force", f"a force periodic in the position with a period of "
                      f"{lam * 1e3:g} mm", "N", lambda s, lam=lam: np.stack(
                          [np.sin(2 * math.pi * s["x"] / lam), np.cos(2 * math.pi * s["x"] / lam)], axis=1)))
    t += [dataclasses.replace(x, joint=True) for x in static]
    for f in MODE_FREQUENCIES:
        for z in MODE_DAMPING:
            t.append(Term(f"mode_{f:g}hz_{z:g}", "force", f"a lightly damped mode at {f:g} Hz (damping ratio {z:g}) "
                          "excited at each breakaway: part of the moving mass on a compliant coupling", "kg",
                          _mode_basis(f, z)))
    sensor = [  # position-sensor terms: fitted jointly with the calibration (Term.joint)
        Term("position_gain", "sensor", "the position sensor reads off in proportion to the position", "",
             lambda s: s["x"] - s["x_mid"]),
        Term("position_quadratic", "sensor", "the position sensor reads off by the square of the position from "
             "mid-stroke", "1/m", lambda s: (s["x"] - s["x_mid"]) ** 2),
        Term("position_cubic", "sensor", "the position sensor reads off by the cube of the position from mid-stroke",
             "1/m^2", lambda s: (s["x"] - s["x_mid"]) ** 3),
        Term("position_lag", "sensor", "the position sensor lags the piston (reads off by a time constant times the "
             "velocity)", "s", lambda s: -s["v"]),
    ]
    t += [dataclasses.replace(x, joint=True) for x in sensor]
    t += [
        Term("spool_offset", "valve", "the spool reads a constant more than the valve model", "V",
             lambda s: np.ones_like(s["u"])),
        Term("spool_gain", "valve", "the spool moves more than the valve model in proportion to the command", "",
             lambda s: s["x_v_model"]),
        Term("spool_sign", "valve", "the spool reads more with the sign of the command", "V", lambda s: np.sign(s["u"])),
        Term("spool_lead", "valve", "the spool leads the valve model (reads more by a time times its rate)", "s",
             lambda s: np.gradient(s["x_v_model"], s["dt"])),
    ]
    return tuple(t)


LIBRARY = _library()


def signals(ev, params, art) -> dict:
    """Per-sample signals the library's bases read, from the recording and the model (SI units)."""
    from ..model.plant import valve_flows

    m = ev.model
    kin = m.kinematics(art)
    P = params.to_array()
    p1 = art.true_pressure(m.p["p1"], "p1")
    p2 = art.true_pressure(m.p["p2"], "p2")
    q1 = np.empty(m.n)
    q2 = np.empty(m.n)
    for k in range(m.n):
        q1[k], q2[k], *_ = valve_flows(m.x_v[k], p1[k], p2[k], P, 0.0)
    return {"p1": p1, "p2": p2, "dp": p1 - p2, "pt": params["tank_pressure"], "ps": params["supply_pressure"],
            "x_v": m.x_v, "u": m.u, "x": kin.xs, "v": kin.v, "a": kin.a, "q1": q1, "q2": q2,
            "x_mid": 0.5 * params["stroke"], "dt": m.dt, "x_v_model": m.valve(params),
            "a_fast": savgol_filter(m.x_p, 7, 2, deriv=2, delta=m.dt)}


def _columns(ev, params, art, term: Term, sig: dict, span: str, left_out: dict) -> list:
    """The residual change (per balance channel) of one unit of ``term`` on ``span``, each column a dict
    channel -> residual-shaped array (NaN where the residual itself leaves a sample out: ``left_out``,
    channel -> mask of the span's residual: a spike, a burst); two columns for a paired term."""
    cols = _raw_columns(ev, params, art, term, sig, span)
    for col in cols:
        for c, v in col.items():
            v[left_out[c]] = np.nan
    return cols


def _raw_columns(ev, params, art, term: Term, sig: dict, span: str) -> list:
    m = ev.model
    sp = m.spans[span]
    sl = slice(sp.start, sp.stop)
    basis = np.asarray(term.basis(sig), float)
    if term.balance == "hydraulic":  # a column is the residual the term explains: minus the residual's change
        return [{c: -v for c, v in m.hydraulic_flow_response(params, art, span, basis).items()}]
    if basis.ndim == 1:
        basis = basis[:, None]
    cols = []
    for j in range(basis.shape[1]):
        b = basis[:, j]
        if term.balance == "force":
            r = np.full(sp.stop - sp.start, np.nan)
            f = m.residuals(params, art, span, ("force",))["force"]
            ok = np.isfinite(f)
            r[ok] = b[sl][ok]
            cols.append({"force": r})
        else:  # valve (the sensor terms are joint: joint_fit)
            cols.append({"x_v": b[sl].copy()})
    return cols


def _vector(ev, params, art, res: dict) -> np.ndarray:
    return residual_vector(ev.model, res, art, params)


def propose(ev, params, art, base_eval: dict, log=None) -> list:
    """The proposal: up to :data:`MAX_TERMS` library terms that explain what ``params``/``art`` leave.

    Parameters
    ----------
    ev : Evaluator
        The recording's evaluator (calibrated).
    params, art : PlantParameters, SensorArtefacts
        The model whose residual is explained (the baseline, or the effects already named).
    base_eval : dict
        That model's held-out evaluation (:meth:`.evaluation.Evaluator.heldout`).
    log : callable, optional
        Progress sink.

    Returns
    -------
    list of Proposal
        Best held-out gain first; empty when no term has a significant held-out gain.
    """
    say = log or (lambda msg: None)
    m = ev.model
    sig = signals(ev, params, art)
    fit_res = m.residuals(params, art, "fit")
    val_res = base_eval["res"]
    left_out = {"fit": {c: ~np.isfinite(np.asarray(r)) for c, r in fit_res.items()},
                "val": {c: ~np.isfinite(np.asarray(r)) for c, r in m.residuals(params, art, "val").items()}}
    found = []
    for balance in ("hydraulic", "force", "sensor", "valve"):
        subs = {"hydraulic": ("hydraulic",), "force": ("force",), "sensor": ("hydraulic", "force"),
                "valve": ("valve",)}[balance]
        chans = channels_of(subs)
        terms = [t for t in LIBRARY if t.balance == balance and not t.joint]
        base_fit = _vector(ev, params, art, {c: fit_res[c] for c in chans})
        for t in (t for t in LIBRARY if t.joint and t.balance == balance):  # each fitted jointly with the calibration
            p = joint_fit(ev, params, art, t, sig, base_eval, float(base_fit @ base_fit))
            if p is not None:
                found.append(p)
                say(f"diagnose: proposal: {balance} balance, {t.words}: coefficient {p.coefficient:.4g} {t.unit} "
                    f"(with the calibration re-fitted), held-out gain {p.heldout_chi2_gain:.0f}")
        if not terms:
            continue
        proj = CalibrationProjection(m, params, art, ev.calibration_params(subs), subs, ev.base_mass)
        y = proj.project(base_fit)
        cols = {}
        for t in terms:
            cs = _columns(ev, params, art, t, sig, "fit", left_out["fit"])
            cols[t.name] = np.stack([proj.project(_vector(ev, params, art, {c: col.get(c, np.zeros_like(fit_res[c]))
                                                                             for c in chans})) for col in cs], axis=1)
        chosen = []
        X = np.zeros((y.size, 0))
        for _ in range(MAX_TERMS):
            best = None
            for t in terms:
                if t in chosen:
                    continue
                Xt = np.concatenate([X, cols[t.name]], axis=1)
                coef, *_ = np.linalg.lstsq(Xt, y, rcond=None)
                gain = float(y @ y - np.sum((y - Xt @ coef) ** 2))
                if best is None or gain > best[1]:
                    best = (t, gain)
            if best is None:
                break
            prev = float(y @ y - np.sum((y - X @ np.linalg.lstsq(X, y, rcond=None)[0]) ** 2)) if X.shape[1] else 0.0
            if best[1] - prev < SIGNIFICANT_GAIN:
                break
            chosen.append(best[0])
            X = np.concatenate([X, cols[best[0].name]], axis=1)
        for t in chosen:
            p = _judge(ev, params, art, t, sig, y, cols[t.name], chans, val_res, base_eval, left_out["val"])
            if p is not None:
                found.append(p)
                say(f"diagnose: proposal: {t.balance} balance, {t.words}: coefficient {p.coefficient:.4g} {t.unit}, "
                    f"held-out gain {p.heldout_chi2_gain:.0f}")
    found.sort(key=lambda p: -p.heldout_chi2_gain)
    return [p for p in found if p.heldout_chi2_gain >= SIGNIFICANT_GAIN][:MAX_TERMS]


def joint_fit(ev, params, art, term: Term, sig: dict, base_eval: dict, fit_chi2: float):
    """One ``joint`` term (a static force or a position-sensor term) fitted jointly with its balances'
    calibration as a change of the model; the Proposal if it is significant on the fit span and its
    coefficient's interval excludes 0.

    Why not a column of the regression: the calibration fitted without the term can have taken it up
    (a 3000 N/m load spring: the viscous coefficient 2.9 times the truth, the regression's spring
    column then gaining 0), and a linear term about that calibration cannot move it back; and the
    LuGre bristles carry any force while the piston sticks (a force added to the residual, not to the
    model, misfits every stick). So a force term is a force on the piston in the model
    (:meth:`.model.BalanceModel.with_extra_force`, the bristle states estimated with it), beside a
    constant force (a spring's rest position, unless the term is the constant), fitted with the force
    balance's calibration (alpha0, alpha1, alpha2, sigma1); a sensor term corrects the measured
    position before both balances (:meth:`.model.BalanceModel.with_position`), fitted with both
    balances' calibration. Both start from the nominal calibration, as the baseline's did, and are
    judged on the validation span with the values found, against ``params``.

    Parameters
    ----------
    ev : Evaluator
        The recording's evaluator.
    params, art : PlantParameters, SensorArtefacts
        The model whose residual is explained (its other effects stay as they are).
    term : Term
        A ``joint`` term.
    sig : dict
        :func:`signals`.
    base_eval : dict
        ``params``' held-out evaluation.
    fit_chi2 : float
        ``params``' whitened chi-square on the fit span, over the term's balances.

    Returns
    -------
    Proposal or None
        ``fitted_with``: the constant force [N] (force terms) and the re-fitted calibration.
    """
    from .evaluation import CALIBRATION_ITERATIONS
    from .fitting import Param, apply_values, fit

    m = ev.model
    B = np.asarray(term.basis(sig), float).reshape(m.n, -1)
    n_term = B.shape[1]
    if term.balance == "force":
        if not term.constant:
            B = np.concatenate([B, np.ones((m.n, 1))], axis=1)
        subs, step = ("force",), 1.0  # a unit of the fit's step: 1 N rms of force

        def term_model(c):
            return m.with_extra_force(B @ c)
    else:  # the LVDT reads x + c basis(x): the balances on the true x, x_meas - c basis(x) solved by iteration
        subs, step = ("hydraulic", "force"), 1e-3  # 1 mm rms of position error

        def term_model(c):
            xs = sig["x"]  # the smoothed measured position; its true value, the basis at it
            for _ in range(SENSOR_ITERATIONS):
                err = np.asarray(term.basis({**sig, "x": xs}), float).reshape(m.n, -1) @ c
                xs = sig["x"] - err
            return m.with_position(m.x_p - err)
    coefs = [Param(f"{term.name}[{j}]", f"term:{j}", term.unit if j < n_term else "N", -1e15, 1e15,
                   step / max(float(np.sqrt(np.mean(B[:, j] ** 2))), 1e-12)) for j in range(B.shape[1])]
    cal = ev.calibration_params(subs)
    start, _ = apply_values(params, art, {p: ev.nominal[p.name] for p in cal}, ev.base_mass)
    r = fit(m, start, art, cal + coefs, subs, max_iter=CALIBRATION_ITERATIONS, base_mass=ev.base_mass,
            term_model=term_model)
    ev.evaluations += r.nfev
    fitted = term_model(np.array([r.values[p] for p in coefs]))
    chans = channels_of(subs)

    v = _vector(ev, r.params, art, fitted.residuals(r.params, art, "fit", subs))
    if fit_chi2 - float(v @ v) < SIGNIFICANT_GAIN:
        return None
    c = np.array([r.values[p] for p in coefs[:n_term]])
    lo_hi = [r.ci95.get(p, (-math.inf, math.inf)) for p in coefs[:n_term]]
    if n_term == 2:  # a sine/cosine pair: the amplitude, its interval from the two coefficients' half-widths
        value = float(np.hypot(*c))
        hw = float(np.hypot(*[(b - a) / 2.0 for a, b in lo_hi]))
        ci = [value - hw, value + hw]
    else:
        value = float(c[0])
        ci = [float(lo_hi[0][0]), float(lo_hi[0][1])]
    if ci[0] <= 0.0 <= ci[1]:
        return None
    with_ = {p.name: float(r.values[p]) for p in cal}
    if term.balance == "force" and not term.constant:
        with_["constant_force_N"] = float(r.values[coefs[-1]])
    return _heldout_proposal(ev, term, chans, base_eval, fitted.residuals(r.params, art, "val", subs), params,
                             r.params, value, ci, with_)


def _heldout_proposal(ev, term, chans, base_eval, after, params, params_after, value, ci, fitted_with=None):
    """The Proposal of a term whose model leaves ``after`` (channel -> validation-span residual) on the
    channels ``chans``: its held-out chi-square gain and block ratios against ``base_eval``, and the
    NRMSE before (``params``) and after (``params_after``, the other channels as before)."""
    val_res = base_eval["res"]
    stats_b = {c: ev.channel_statistics(c, val_res[c]) for c in chans}
    stats_a = {c: ev.channel_statistics(c, after[c]) for c in chans}
    full = dict(val_res)
    full.update(after)
    before_fit = ev.nrmse(val_res, params)
    after_fit = ev.nrmse(full, params_after)
    return Proposal(balance="hydraulic p1/p2" if term.balance == "hydraulic" else term.balance, term=term.name,
                    words=term.words, unit=term.unit, coefficient=value, ci95=ci,
                    heldout_chi2_gain=float(sum(stats_b[c]["chi2"] - stats_a[c]["chi2"] for c in chans)),
                    fit_before={c: before_fit[c] for c in chans}, fit_after={c: after_fit[c] for c in chans},
                    block_ratio_before={c: stats_b[c]["block_ratio"] for c in chans},
                    block_ratio_after={c: stats_a[c]["block_ratio"] for c in chans}, fitted_with=fitted_with or {})


def _judge(ev, params, art, term, sig, y, X, chans, val_res, base_eval, left_out):
    """One term alone: its fit-span coefficient (with the 95 % interval of least squares on whitened
    residuals), then its held-out chi-square gain with that coefficient on the validation span."""
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ coef
    dof = max(y.size - X.shape[1], 1)
    s2 = max(float(r @ r) / dof, 1.0)
    cov = np.linalg.pinv(X.T @ X) * s2
    if X.shape[1] == 2:  # a sine/cosine pair: the amplitude
        amp = float(np.hypot(*coef))
        se = float(np.sqrt(max((coef @ cov @ coef) / max(amp * amp, 1e-300), 0.0)))
        value, ci = amp, [amp - 1.96 * se, amp + 1.96 * se]
    else:
        value = float(coef[0])
        se = float(np.sqrt(max(cov[0, 0], 0.0)))
        ci = [value - 1.96 * se, value + 1.96 * se]
    if ci[0] <= 0.0 <= ci[1]:
        return None
    val_cols = _columns(ev, params, art, term, sig, "val", left_out)
    after = {c: np.asarray(val_res[c]) - sum(k * col.get(c, 0.0) for k, col in zip(coef, val_cols)) for c in chans}
    return _heldout_proposal(ev, term, chans, base_eval, after, params, params, value, ci)

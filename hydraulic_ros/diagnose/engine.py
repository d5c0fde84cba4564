"""Time-domain diagnosis: recalibrate, then look for missing physics, judged on held-out data.

1. The recording is cut into a fit span (the first ``fit_fraction``) and a validation span.
   Mains hum is found in the pressure channels' hydraulic residual and removed (a sensor
   artefact, reported under ``sensor_artefacts``).
2. **Recalibration**: the parameters a user most often has wrong (``beta``, ``Cv`` in the
   hydraulic balance; ``alpha0``, ``alpha1``, ``alpha2``, ``sigma1`` in the force balance; never
   the piston's ``mass``) are re-fitted on the fit span. The recalibrated model is the baseline.
3. **Candidates**: every catalogue effect (each of its forms) is fitted on the fit span together
   with the calibration parameters of the balances it shows in.
4. **Held-out judgement** (:mod:`.verdict`): residual statistics of the baseline and of every
   candidate on the validation span decide between ``none``, one effect, ``ambiguous`` and
   ``unexplained``.

The balances are the subsystem residuals of :mod:`.balances` (valve, hydraulics driven by the
measured motion, force balance), not a replay of the whole plant: the whole plant's breakaway
instants are chaotic (module docstring there), the subsystems' residuals are white noise at the
sensors' level when the model is right.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from . import effects as effects_pkg
from .balances import BURST_ACCEL, BURST_ACCEL_SHORT, BURST_PAD
from .fitting import (BLOCK, CalibrationProjection, Param, apply_values, channel_statistics, current_value, fit,
                      fit_profiled, residual_vector)
from .model import CHANNELS, WINDOW, BalanceModel
from .residuals import classify_regime
from .sensors import SensorArtefacts
from .supply import analyse_supply, supply_verdict
from .verdict import judge

MIN_DURATION = 4.0  # s
CALIBRATION = (("beta", "hydraulic", "Pa"), ("Cv", "hydraulic", "m^3/(s V sqrt(Pa))"), ("alpha0", "force", "N"),
               ("alpha1", "force", "N"), ("alpha2", "force", "N s/m"), ("sigma1", "force", "N s/m"))
CALIBRATION_RANGE = 3.0  # a calibrated parameter stays within a factor of 3 of its nominal value
CALIBRATION_PRIOR = 0.1  # sd of log(fitted/nominal): where the fit span cannot tell, stay near the nominal
CALIBRATION_ITERATIONS = 8  # Levenberg-Marquardt Jacobians of a calibration fit
FIRST_CALIBRATION_ITERATIONS = 3  # ... of the first one (only the mains-hum search uses it)
PROFILED_ITERATIONS = 3  # ... of a candidate's fit with the calibration profiled out
FIT_ITERATIONS = 3  # ... of its joint refinement with the calibration
POLISH_ITERATIONS = 60  # ... of the best candidates' final joint fit: a cap, LM stops once converged (an 8000 N/m spring whose baseline calibration ran to its bounds needed 12 and 41-60 on two recordings; 6 stopped at 7762 and 2105 N/m)
STRUCTURE_ITERATIONS = 5  # ... of the validation-span recalibration behind the whiteness judgement
STRUCTURE_CANDIDATES = 5  # candidates (best held-out gains) whose structure is judged
SEEDS_REFINED = 1  # start points refined by the local fit
POLISHED = 3  # best candidates refitted jointly with their calibration parameters, longer


class Diagnosis:
    """One recording under diagnosis: the balance model, the recalibrated baseline, candidate fits."""

    def __init__(self, rec, params, fit_fraction: float = 0.6, log=None):
        self.rec = rec
        self.nominal = params
        self.base_mass = params["mass"]
        self.log = log or (lambda msg: print(msg, file=sys.stderr))
        self.model = BalanceModel(rec, params["stroke"], fit_fraction)
        m = self.model
        if len(m.spans["fit"].windows) < 2 or len(m.spans["val"].windows) < 2:
            raise ValueError(f"recording is {rec.duration:.2f} s: too short for fit and validation "
                             f"(needs at least {MIN_DURATION:g} s)")
        self.cal = None
        self.evaluations = 0

    # -- calibration ------------------------------------------------------------
    def calibration_params(self, subsystems) -> list:
        out = []
        for name, sub, unit in CALIBRATION:
            if sub in subsystems:
                v = self.nominal[name]
                out.append(Param(name, f"plant:{name}", unit, v / CALIBRATION_RANGE, v * CALIBRATION_RANGE, 1.0,
                                 log=True, prior=(v, CALIBRATION_PRIOR)))
        return out

    def calibrate(self, params=None, iterations: int | None = None):
        """Recalibrated baseline: hydraulic and force parameters fitted on the fit span, each
        balance on its own (they share no calibration parameter)."""
        params = params or self.nominal
        art = SensorArtefacts()
        vals, ci = {}, {}
        for sub in ("hydraulic", "force"):
            r = fit(self.model, params, art, self.calibration_params((sub,)), (sub,),
                    max_iter=iterations or CALIBRATION_ITERATIONS)
            self.evaluations += r.nfev
            params = r.params
            vals.update(r.values)
            ci.update(r.ci95)
        self.cal_values, self.cal_ci = vals, ci
        self.cal = (params, art)
        self._base_fit_res = self.model.residuals(params, art, "fit")
        return params

    # -- helpers the effect modules' guesses use --------------------------------------
    def force_residual_and_position(self):
        """Baseline force residual on the fit span and the piston position there."""
        sp = self.model.spans["fit"]
        return self._base_fit_res["force"], self.model.x_p[sp.start:sp.stop]

    def positions_moved(self):
        """Positions (fit span, outside bursts) where the piston moved."""
        sp = self.model.spans["fit"]
        kin = self.model.kinematics(SensorArtefacts())
        x, v = kin.xs[sp.start:sp.stop], kin.v[sp.start:sp.stop]
        ok = ~self.model.bad[sp.start:sp.stop] & (np.abs(v) > 1e-3)
        return x[ok] if ok.sum() > 100 else x

    def linear_fit(self, subsystem: str, perturbations) -> tuple:
        """Linearised fit-span least squares: the baseline residual of ``subsystem``'s channels explained
        by the residual changes that each of ``perturbations`` ({target: value} dicts applied to the
        baseline) causes, with the calibration directions projected out. Returns (gain in
        noise-normalised sum of squares, coefficients)."""
        params, art = self.cal
        subs = (subsystem,)
        proj = self.projection(subs)
        base = residual_vector(self.model, {c: self._base_fit_res[c] for c in _channels(subs)}, art, params)
        cols = []
        for targets in perturbations:
            vals = {Param(k, k, "", -1e30, 1e30, 1.0): v for k, v in targets.items()}
            p1, a1 = apply_values(params, art, vals, self.base_mass)
            r1 = residual_vector(self.model, self.model.residuals(p1, a1, "fit", subs), a1, p1)
            cols.append(proj.project(r1 - base))
            self.evaluations += 1
        X = np.stack(cols, axis=1)
        y = proj.project(base)
        coef, *_ = np.linalg.lstsq(X, -y, rcond=None)
        gain = float(y @ y - np.sum((y + X @ coef) ** 2))
        return gain, coef

    def linear_gain(self, channel, targets: dict, linear: str):
        """Gain and value of one parameter (``linear``, set in ``targets`` to a trial value) fitted
        linearly on the baseline (:meth:`linear_fit`)."""
        gain, coef = self.linear_fit("force" if channel == "force" else "hydraulic", [targets])
        return gain, float(coef[0]) * targets[linear]

    def ripple_sensitivity(self, span: str):
        """(sample index of the span's hydraulic windows, {channel: k}) with ``k`` [1/s] the pressure
        rate of each chamber per pascal of supply ripple on the recalibrated model: ``beta/V Cv |x_v|
        / (2 sqrt(Ps - p))`` for the chamber the spool connects to supply, 0 for the other."""
        m = self.model
        params, _ = self.cal
        idx = m._window_index(m.spans[span].windows)
        x, xv = m.x_p[idx], m.x_v[idx]
        ps = params["supply_pressure"]
        v1 = params["dead_volume_1"] + params.area_1 * x
        v2 = params["dead_volume_2"] + params.area_2 * (params["stroke"] - x)
        k = {"p1": params["beta"] / v1 * params["Cv"] * np.maximum(xv, 0)
             / (2 * np.sqrt(np.maximum(ps - m.p["p1"][idx], 1e4))),
             "p2": -params["beta"] / v2 * params["Cv"] * np.minimum(xv, 0)
             / (2 * np.sqrt(np.maximum(ps - m.p["p2"][idx], 1e4)))}
        return idx, k

    def ripple_line(self, f_lo, f_hi, candidates: int = 40):
        """(frequency, phase, amplitude) of the strongest supply-ripple line in the fit span's baseline
        pressure residual: a matched filter against white pressure noise.

        A ripple ``A sin(w t + phase)`` on the supply changes the pressure rate of the chamber the
        spool connects to supply by ``k(t) A sin(w t + phase)`` with ``k = beta/V Cv |x_v| / (2
        sqrt(Ps - p))``, so a window's pressure residual carries its integral (minus the window's
        mean: each window's initial pressures are estimated). The correlation of the residual ``y``
        with that integrated basis equals the Fourier transform of ``k(t) Y(t) dt``, where ``Y`` is
        the reverse cumulative sum of the window's mean-free residual: one FFT gives every
        frequency. Its power times ``w^2`` (the basis' norm falls as ``1/w^2``) ranks the
        frequencies; the best ``candidates`` local maxima (away from the mains hum found on the
        sensors) are then fitted exactly by linear least squares on the two integrated basis
        columns, and the largest reduction of the residual's sum of squares wins. (Differentiating
        the residual instead turns the pressure noise blue and the search then picks a spurious
        line near the Nyquist frequency.)"""
        m = self.model
        idx, k = self.ripple_sensitivity("fit")
        res = self._base_fit_res
        dt = m.dt
        t = m.rec.t[idx]
        n = int(idx.max()) + 1
        g = np.zeros(n)
        for c in ("p1", "p2"):
            y = res[c] - res[c].mean(axis=1, keepdims=True)
            rev = np.cumsum(y[:, ::-1], axis=1)[:, ::-1]
            np.add.at(g, idx.ravel(), (k[c] * rev * dt).ravel())
        nfft = 4 * n
        spec = np.fft.rfft(g, nfft)
        f = np.fft.rfftfreq(nfft, dt)
        score = np.abs(spec) ** 2 * f ** 2
        band = (f >= f_lo) & (f <= f_hi)
        for h in getattr(m, "hum", {}).values():  # a line at the sensors' hum frequency is the hum's
            band &= np.abs(f - h["frequency_hz"]) > 0.5
        peaks = np.flatnonzero(band[1:-1] & (score[1:-1] >= score[:-2]) & (score[1:-1] >= score[2:])) + 1
        if peaks.size == 0:
            return float(0.5 * (f_lo + f_hi)), 0.0, 0.0
        peaks = peaks[np.argsort(score[peaks])[::-1][:candidates]]
        yv = np.concatenate([res["p1"].ravel(), res["p2"].ravel()])
        best = (-np.inf, float(f[peaks[0]]), 0.0, 0.0)
        for fi in f[peaks]:
            w = 2.0 * np.pi * fi
            cols = []
            for trig in (np.sin, np.cos):
                parts = []
                for c in ("p1", "p2"):
                    b = np.cumsum(k[c] * trig(w * t), axis=1) * dt
                    parts.append((b - b.mean(axis=1, keepdims=True)).ravel())
                cols.append(np.concatenate(parts))
            X = np.stack(cols, axis=1)
            coef, *_ = np.linalg.lstsq(X, yv, rcond=None)
            gain = float(yv @ yv - np.sum((yv - X @ coef) ** 2))
            if gain > best[0]:
                best = (gain, float(fi), float(np.arctan2(coef[1], coef[0])), float(np.hypot(coef[0], coef[1])))
        _, fr, phase, amp = best
        return fr, phase, float(min(amp, 2e5))

    # -- candidates ---------------------------------------------------------------------
    def projection(self, subsystems):
        """The calibration projection of a set of balances (computed once per set)."""
        key = tuple(sorted(subsystems))
        cache = self.__dict__.setdefault("_proj", {})
        if key not in cache:
            params, art = self.cal
            cache[key] = CalibrationProjection(self.model, params, art, self.calibration_params(key), key,
                                               self.base_mass)
            self.evaluations += cache[key].evaluations
        return cache[key]

    def fit_candidate(self, effect, variant, polish: bool = False, start=None):
        """Fit one form of an effect on the fit span, the calibration parameters of its balances
        profiled out linearly (``polish``: then fitted jointly, from ``start``, a FitResult)."""
        params, art = self.cal
        if variant.fixed:
            params, art = apply_values(params, art, {Param(t, t, "", -1e30, 1e30, 1.0): v for t, v in variant.fixed},
                                       self.base_mass)
        subs = tuple(effect.fit_subsystems or effect.subsystems)
        cal_free = self.calibration_params(subs)
        if polish:
            vals = [start.values.get(p) for p in cal_free] + [start.values[p] for p in variant.params]
            r = fit(self.model, params, art, cal_free + list(variant.params), subs, start=vals,
                    max_iter=POLISH_ITERATIONS, base_mass=self.base_mass)
            self.evaluations += r.nfev
            return self._recalibrate_rest(effect, r)
        seeds = effect.guess(self, variant) if effect.guess is not None else None
        if seeds is None:
            main = variant.params[0]
            seeds = [(g,) for g in main.grid] or [(current_value(params, art, main, self.base_mass),)]
        proj = self.projection(subs)
        if len(seeds) > SEEDS_REFINED:
            costs = []
            for s in seeds:
                vals = {p: min(max(v, p.low), p.high) for p, v in zip(variant.params, s)}
                try:
                    pp, aa = apply_values(params, art, vals, self.base_mass)
                    r = proj.project(residual_vector(self.model, self.model.residuals(pp, aa, "fit", subs), aa, pp))
                    costs.append(float(np.sum(np.sqrt(1 + (r / 3) ** 2))))
                except Exception:  # an invalid start (parameter validation): skip it
                    costs.append(np.inf)
                self.evaluations += 1
            order = np.argsort(costs)
            seeds = [seeds[i] for i in order[:SEEDS_REFINED]]
        best = None
        for s in seeds:
            r = fit_profiled(self.model, params, art, variant.params, subs, proj, s, self.base_mass,
                             max_iter=PROFILED_ITERATIONS)
            self.evaluations += r.nfev
            if best is None or r.cost < best.cost:
                best = r
        # joint refinement with the calibration (the linearised calibration is crude when a parameter
        # must move far, e.g. beta beside entrained air)
        vals = [best.values.get(p) for p in cal_free] + [best.values[p] for p in variant.params]
        r = fit(self.model, params, art, cal_free + list(variant.params), subs, start=vals,
                max_iter=FIT_ITERATIONS, base_mass=self.base_mass)
        self.evaluations += r.nfev
        return self._recalibrate_rest(effect, r)

    def _recalibrate_rest(self, effect, r):
        """The calibration of the balances an effect shows in but is not fitted on, re-fitted there
        with the effect as fitted (a sensor lag fitted on the hydraulics changes the kinematics the
        force balance was calibrated with)."""
        rest = [s for s in effect.subsystems if s not in (effect.fit_subsystems or effect.subsystems)
                and s in ("hydraulic", "force")]
        if not rest:
            return r
        r2 = fit(self.model, r.params, r.art, self.calibration_params(rest), tuple(rest), max_iter=FIT_ITERATIONS,
                 base_mass=self.base_mass)
        self.evaluations += r2.nfev
        r.params = r2.params
        r.values.update(r2.values)
        return r

    # -- held-out -------------------------------------------------------------------------
    def heldout(self, params, art, subsystems=("valve", "hydraulic", "force"), base=None):
        """Validation-span residuals and per-channel statistics (channels of balances not in
        ``subsystems`` are copied from ``base``)."""
        m = self.model
        res = dict(base["res"]) if base else {}
        res.update(m.residuals(params, art, "val", subsystems))
        sp = m.spans["val"]
        u = m.u[sp.start:sp.stop]
        uw = m.u[m._window_index(sp.windows)]
        sig = self.heldout_sigma
        stats = {}
        for c in CHANNELS:
            if base and c not in _channels(subsystems):
                stats[c] = base["stats"][c]
                continue
            stats[c] = channel_statistics(res[c], sig[c], uw if c in ("p1", "p2") else u)
        return {"res": res, "stats": stats, "chi2": float(sum(s["chi2"] for s in stats.values()))}


    def structure(self, params, art, subsystems=("hydraulic", "force"), base=None):
        """What the model's *form* leaves on the validation span: the calibration parameters of
        ``subsystems`` re-fitted there (the effect's own parameters stay as fitted on the fit span),
        then per-channel statistics. A calibration extrapolated from the fit span (a viscous
        coefficient fitted at low speed, validated at high speed) leaves slow structure that is a
        recalibration, not missing physics; this separates the two. Channels of other balances are
        copied from ``base`` (a previous ``structure`` result)."""
        m = self.model
        pp = params
        for sub in ("hydraulic", "force"):
            if sub in subsystems:
                free = [p for p in self.calibration_params((sub,))]
                r = fit(m, pp, art, free, (sub,), span="val", max_iter=STRUCTURE_ITERATIONS,
                        base_mass=self.base_mass)
                self.evaluations += r.nfev
                pp = r.params
        subs = tuple(s for s in ("valve", "hydraulic", "force") if s in subsystems or base is None)
        return self.heldout(pp, art, subs, base)


def _channels(subsystems):
    from .model import SUBSYSTEM_CHANNELS
    return {c for s in subsystems for c in SUBSYSTEM_CHANNELS[s]}


def _nrmse(res, model, params, span="val"):
    """rms(residual)/std(measured) per channel on the validation span (design-page NRMSE; for the
    force balance the std of the driving force A1 p1 - A2 p2 - m x'' outside bursts)."""
    sp = model.spans[span]
    sl = slice(sp.start, sp.stop)
    meas = {"x_v": model.x_v[sl], "p1": model.p["p1"][sl], "p2": model.p["p2"][sl]}
    out = {}
    for c in CHANNELS:
        r = np.asarray(res[c]).ravel()
        r = r[np.isfinite(r)]
        if c == "force":
            kin = model.kinematics(SensorArtefacts())
            f = (model.p["p1"][sl] * params.area_1 - model.p["p2"][sl] * params.area_2
                 - params["mass"] * kin.a[sl])
            s = float(np.std(f[~model.bad[sl]]))
        else:
            s = float(np.std(meas[c]))
        out[c] = float(np.sqrt(np.mean(r ** 2)) / s) if s > 0 and r.size else float("nan")
    return out


def diagnose(rec, params, effect_names=None, fit_fraction=0.6, log=None):
    """Full diagnosis of a recording; returns (report dict, plot data)."""
    t0 = time.perf_counter()
    dg = Diagnosis(rec, params, fit_fraction, log=log)
    say = dg.log
    m = dg.model
    # 1. mains hum, found against the nominal model, then against the recalibrated one
    m.remove_mains_hum(params)
    cal_params = dg.calibrate(iterations=FIRST_CALIBRATION_ITERATIONS)
    hum = m.remove_mains_hum(cal_params)
    # noise levels from the recalibrated model's residual (white part), then the final calibration
    m.set_noise_from(m.residuals(cal_params, SensorArtefacts(), "all"))
    cal_params = dg.calibrate(cal_params)
    dg.heldout_sigma = dict(m.sigma)
    say(f"diagnose: {rec.duration:.1f} s recording, noise x_v {m.sigma['x_v']:.2g} V, p1 {m.sigma['p1']:.3g} Pa, "
        f"p2 {m.sigma['p2']:.3g} Pa, force {dg.heldout_sigma['force']:.3g} N; mains hum "
        + (", ".join(f"{c} {h['amplitude_pa']:.0f} Pa at {h['frequency_hz']:.2f} Hz" for c, h in hum.items()) or "none"))
    calibration = {}
    for p, v in dg.cal_values.items():
        lo, hi = dg.cal_ci.get(p, (float("nan"), float("nan")))
        calibration[p.name] = {"nominal": float(params[p.name]), "fitted": float(v), "ci95": [float(lo), float(hi)],
                               "unit": p.unit}
    say("diagnose: recalibrated " + ", ".join(f"{k} {d['nominal']:.4g} -> {d['fitted']:.4g}"
                                              for k, d in calibration.items()))
    base = dg.heldout(*dg.cal)
    base_nom = dg.heldout(params, SensorArtefacts())
    say("diagnose: held-out block ratio (1 = white at the noise level) " +
        ", ".join(f"{c} {base['stats'][c]['block_ratio']:.2f}" for c in CHANNELS))
    # 2. candidates
    cands = []
    limits = {}
    for eff in effects_pkg.load(effect_names):
        if eff.limit is not None:
            limits[eff.name] = eff.limit(dg)
        for var in eff.variants:
            r = dg.fit_candidate(eff, var)
            if r is None:
                continue
            ho = dg.heldout(r.params, r.art, eff.subsystems, base)
            c = {"effect": eff.name, "kind": eff.kind, "form": var.label, "subsystems": list(eff.subsystems),
                 "signature": eff.signature, "separating_test": eff.separating_test,
                 "lookalikes": list(eff.lookalikes), "_effect": eff, "_variant": var}
            _fill(c, r, ho, base, m)
            cands.append(c)
            vals = {k: v for k, v in c["params"].items() if not isinstance(v, str)}
            say(f"diagnose: {eff.name:30s} {var.label:12s} "
                + ", ".join(f"{k} = {v:.4g}" for k, v in vals.items())
                + f"  held-out gain {cands[-1]['heldout_chi2_gain']:.0f}, block ratios "
                + " ".join(f"{ho['stats'][c]['block_ratio']:.2f}" for c in CHANNELS))
    # 3. the best candidates (by held-out gain) refitted jointly with their calibration
    for c in sorted(cands, key=lambda c: -c["heldout_chi2_gain"])[:POLISHED]:
        r = dg.fit_candidate(c["_effect"], c["_variant"], polish=True, start=c["_fit"])
        ho = dg.heldout(r.params, r.art, c["_effect"].subsystems, base)
        if ho["chi2"] < c["_ho"]["chi2"]:
            _fill(c, r, ho, base, m)
        say(f"diagnose: polished {c['effect']} {c['form']}: held-out gain {c['heldout_chi2_gain']:.0f}")
    # 4. structure left on the validation span once only the calibration is re-fitted there
    base_struct = dg.structure(*dg.cal, ("valve", "hydraulic", "force"))
    base["structure"] = base_struct["stats"]
    for c in sorted(cands, key=lambda c: -c["heldout_chi2_gain"])[:STRUCTURE_CANDIDATES]:
        if c["heldout_chi2_gain"] <= 0:
            continue
        st = dg.structure(c["_fit"].params, c["_fit"].art, c["_effect"].subsystems, base_struct)
        c["structure"] = {ch: _public(st["stats"][ch]) for ch in CHANNELS}
        c["recalibrated_chi2_gain"] = float(base_struct["chi2"] - st["chi2"])
    say("diagnose: structure with the calibration re-fitted on the validation span, baseline: " +
        ", ".join(f"{ch} {base['structure'][ch]['block_ratio']:.2f}" for ch in CHANNELS))
    verdict, chosen = judge(dg, base, cands)
    # 5. a recorded supply pressure tests the supply effects directly (diagnose/supply.py)
    hum_f = next((h["frequency_hz"] for h in hum.values()), None)
    supply = analyse_supply(rec, dg.cal[0], m.n_fit, hum_f)
    if supply is not None:
        named = supply["named"]
        say("diagnose: recorded p_s: level {:.4g} Pa (nominal {:.4g}), ".format(supply["level"]["fitted"],
                                                                            supply["level"]["nominal"])
            + "; ".join(f"{c['effect']} held-out gain {c['heldout_chi2_gain']:.0f}" for c in supply["candidates"]))
        if named and verdict["effect"] in ("none", "unexplained", "ambiguous", named["effect"]):
            verdict, chosen = supply_verdict(supply), None
        elif named:  # two effects at once: the balances' verdict stands, the measured one is said
            verdict["statement"] += "; also measured on the recorded p_s: " + supply_verdict(supply)["statement"]
    best_per_effect = {}
    for c in sorted(cands, key=lambda c: -c["heldout_chi2_gain"]):
        best_per_effect.setdefault(c["effect"], c)
    imp = chosen["_ho"] if chosen else base
    report = {
        "recording": {"source": rec.source, "duration_s": rec.duration, "dt_s": rec.dt,
                      "closed_loop": rec.x_ref is not None, "sampling": dict(getattr(rec, "sampling", {}) or {}),
                      "warnings": list(getattr(rec, "warnings", []) or [])},
        "noise": {c: float(s) for c, s in dg.heldout_sigma.items()},
        "sensor_artefacts": {"mains_hum": hum},
        "validation": {"t_start": float(rec.t[m.spans["val"].start]), "t_end": float(rec.t[m.n - 1])},
        "fit_span": {"t_start": float(rec.t[0]), "t_end": float(rec.t[m.spans["fit"].stop - 1])},
        "method": {"balances": "valve from command; hydraulics from measured motion, windows of "
                               f"{WINDOW * m.dt:g} s with estimated initial pressures; force balance outside "
                               "stick-slip bursts with the bristle state re-estimated after each burst",
                   "block_samples": BLOCK, "burst_accel_m_s2": [BURST_ACCEL, BURST_ACCEL_SHORT],
                   "burst_pad_samples": BURST_PAD, "force_share_used": float(np.mean(~m.bad)),
                   "replay_evaluations": int(dg.evaluations)},
        "calibration": calibration,
        "baseline": {"fit": _nrmse(base["res"], m, dg.cal[0]), "heldout": {c: _public(base["stats"][c]) for c in CHANNELS},
                     "nominal_heldout": {c: _public(base_nom["stats"][c]) for c in CHANNELS},
                     "structure": {c: _public(base["structure"][c]) for c in CHANNELS}},
        "mismatch": mismatch_windows(dg, base),
        "candidates": [{k: v for k, v in c.items() if not k.startswith("_")}
                       for c in sorted(best_per_effect.values(), key=lambda c: -c["heldout_chi2_gain"])],
        "forms_tried": [{"effect": c["effect"], "form": c["form"], "params": c["params"],
                         "heldout_chi2_gain": c["heldout_chi2_gain"]} for c in cands],
        "verdict": verdict,
        "detection_limits": limits,
        "supply": supply,
        "improved": {"fit": _nrmse(imp["res"], m, dg.cal[0]), "effect": verdict["effect"],
                     "heldout": {c: _public(imp["stats"][c]) for c in CHANNELS}},
        "parameters": written_parameters(dg, chosen, supply),
        "wall_s": time.perf_counter() - t0,
    }
    plot = {"dg": dg, "base": base, "improved": imp}
    say(f"diagnose: verdict {verdict['effect']}: {verdict['statement']}")
    return report, plot


def _fill(c, r, ho, base, m):
    """Candidate row fields from a fit and its held-out evaluation."""
    names = {p.name for p in c["_variant"].params}
    c["params"] = dict(c["_variant"].report) | {p.name: float(v) for p, v in r.values.items() if p.name in names}
    c["ci95"] = {p.name: [float(a), float(b)] for p, (a, b) in r.ci95.items() if p.name in names}
    c["recalibrated"] = {p.name: float(v) for p, v in r.values.items() if p.name not in names}
    c["heldout_chi2_gain"] = float(base["chi2"] - ho["chi2"])
    c["effect_size"] = _effect_size(ho, base, m, periodic=c["_effect"].periodic)
    c["heldout"] = {ch: _public(ho["stats"][ch]) for ch in CHANNELS}
    c["fit"] = _nrmse(ho["res"], m, r.params)
    c["evaluations"] = r.nfev
    c["_ho"], c["_fit"] = ho, r


def _effect_size(ho, base, m, periodic: bool = False) -> float:
    """How far a candidate's held-out prediction departs from the baseline's, in what a 50-sample
    (``BLOCK``) held-out test resolves: the largest channel rms of the block means of the residual
    difference over the channel's block noise (sigma / sqrt(50)). Below 1 an effect changes nothing
    a held-out test could see, however significant its fit.

    ``periodic`` (a line, e.g. a pump ripple): block means average a line away (sinc(f BLOCK dt):
    0.64 at 10 Hz, 0 at 20 Hz), so the line's own amplitude, sqrt(2) times the difference's rms per
    sample, is compared with the same block noise: a line moves the prediction by its amplitude at
    its crests, as a slow change moves it by its block mean."""
    from .fitting import BLOCK, _blocks
    out = 0.0
    for ch in CHANNELS:
        d = np.asarray(ho["res"][ch]) - np.asarray(base["res"][ch])
        d, crest = (d[np.isfinite(d)], np.sqrt(2.0)) if periodic else (_blocks(d, BLOCK), 1.0)
        if d.size:
            out = max(out, float(crest * np.sqrt(np.mean(d ** 2)) / (m.sigma[ch] / np.sqrt(BLOCK))))
    return out


def _public(st: dict) -> dict:
    return {k: v for k, v in st.items() if k in ("rms_over_noise", "block_ratio", "xcorr_u", "n", "chi2")}


def written_parameters(dg, chosen, supply=None) -> dict:
    """The parameter set the diagnosis ends with, as PlantParameters names: the recalibrated model,
    with a named effect the model fitted with it (its extension parameters and the calibration
    re-fitted beside it); sensor artefacts (pressure offset/gain, position lag, mains hum) by name.
    An ambiguous or unexplained verdict writes the recalibration only. A supply effect measured on a
    recorded ``p_s`` (``supply["named"]``, when it is the verdict: ``chosen`` None) adds its
    parameters (``supply_droop``; ``supply_ripple_amplitude``, ``_frequency``, ``_phase``)."""
    params, art = (chosen["_fit"].params, chosen["_fit"].art) if chosen else dg.cal
    out = {"plant": params.to_dict(), "sensor": art.to_parameters(), "effect_parameters": [],
           "recalibrated_with_effect": {}}
    if chosen:
        targets = [p.target for p in chosen["_variant"].params] + [t for t, _ in chosen["_variant"].fixed]
        out["effect_parameters"] = sorted({t.partition(":")[2] for t in targets if t.startswith("plant:")}
                                          | ({"mass"} if "payload" in targets else set()))
        out["recalibrated_with_effect"] = {k: v for k, v in chosen["recalibrated"].items()}
    named = (supply or {}).get("named")
    if chosen is None and named:
        plant = ({"supply_droop": named["params"]["supply_droop"]} if named["effect"] == "supply_pressure_drop" else
                 {f"supply_ripple_{k}": named["params"][k] for k in ("amplitude", "frequency", "phase")})
        out["plant"].update(plant)
        out["effect_parameters"] = sorted(plant)
    for c, h in dg.model.hum.items():
        out["sensor"][f"mains_hum_{c}_amplitude"] = float(h["amplitude_pa"])
        out["sensor"][f"mains_hum_{c}_frequency"] = float(h["frequency_hz"])
        out["sensor"][f"mains_hum_{c}_phase"] = float(h["phase_rad"])
    return out


def mismatch_windows(dg, base, top: int = 8) -> list:
    """Where the baseline misses the recording: validation windows (and, for the force balance,
    stretches of the same length) whose block ratio is far above the noise, merged, with regime."""
    m = dg.model
    sp = m.spans["val"]
    rows = []
    L = m.window
    for c in CHANNELS:
        sig = dg.heldout_sigma[c]
        r = base["res"][c]
        if r.ndim == 1:
            nw = r.size // L
            r = r[:nw * L].reshape(nw, L)
            starts = sp.start + np.arange(nw) * L
        else:
            starts = sp.windows
        ratios = []
        for row in r:
            st = channel_statistics(row, sig)
            ratios.append(st["block_ratio"] if np.isfinite(st["block_ratio"]) else 0.0)
        ratios = np.asarray(ratios)
        flagged = np.flatnonzero(ratios > 4.0)
        groups = []
        for k in flagged:
            if groups and k == groups[-1][-1] + 1:
                groups[-1].append(k)
            else:
                groups.append([k])
        tot = float(np.sum(np.maximum(ratios - 1.0, 0.0)))
        for g in groups:
            s0, s1 = int(starts[g[0]]), int(starts[g[-1]] + L - 1)
            rows.append({"channel": c, "t_start": float(m.rec.t[s0]), "t_end": float(m.rec.t[min(s1, m.n - 1)]),
                         "regime": classify_regime(m.rec, _Smooth(m), s0, min(s1, m.n - 1)),
                         "share": float(np.sum(ratios[g] - 1.0) / tot) if tot > 0 else 0.0,
                         "excess_over_noise": float(np.mean(ratios[g]))})
    rows.sort(key=lambda r: -r["share"] * r["excess_over_noise"])
    return rows[:top]


class _Smooth:
    """The smoothed signals classify_regime reads."""

    def __init__(self, m):
        kin = m.kinematics(SensorArtefacts())
        self.v_p, self.x_p, self.x_v = kin.v, kin.xs, m.x_v

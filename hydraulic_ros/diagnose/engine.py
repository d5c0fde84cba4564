"""Time-domain diagnosis: baseline replay, mismatch location, candidate fits, ranking, verdict.

Fit span = the first ``fit_fraction`` of the recording, validation = the rest
(a different excitation in the generator's recordings). Costs are the
concentrated Gaussian log-likelihood sum_c n log(MSE_c) of the windowed
replay residuals; the held-out score adds a BIC penalty k log(n_eff).
"""
from __future__ import annotations

import sys
import time

import numpy as np
from scipy.optimize import minimize_scalar

from . import effects as effects_pkg
from .ranking import bic, cross_correlation, ljung_box, nrmse
from .replay import CHANNELS, SensorArtefacts, Smoothed, measured_windows, replay
from .residuals import balance_residuals, classify_regime, noise_levels

WINDOW = 500  # samples per shooting window
SKIP = 20  # samples skipped after each re-initialisation
MIN_DURATION = 4.0  # s
DETECT_GAIN = 0.15  # relative held-out NRMSE improvement of a channel needed to name an effect
DETECT_BIC = 50.0  # held-out BIC improvement needed
TIE = 0.15  # candidates within this fraction of the best improvement are a tie
UNEXPLAINED_RATIO = np.array([100.0, 9.0, 9.0, 9.0])  # held-out MSE / noise variance (x_p, p1, p2, x_v) beyond the replay floor
CORR_TIME = 0.02  # s, residual decorrelation time assumed for n_eff


class Diagnosis:
    """Holds a recording, its smoothed signals, windows and noise levels."""

    def __init__(self, rec, params, fit_fraction=0.6, n_sub=2, log=None):
        self.rec, self.params, self.n_sub = rec, params, n_sub
        self.log = log or (lambda msg: print(msg, file=sys.stderr))
        self.sm = Smoothed(rec)
        self.sigma = noise_levels(rec)
        self.w = 1.0 / self.sigma
        L = WINDOW
        n = rec.n
        self.n_fit = int(fit_fraction * n)
        self.fit_starts = np.arange(0, self.n_fit - L + 1, L)
        self.val_starts = np.arange(self.n_fit, n - L + 1, L)
        if len(self.fit_starts) < 2 or len(self.val_starts) < 2:
            raise ValueError(f"recording is {rec.duration:.2f} s: too short for fit and validation "
                             f"(needs at least {MIN_DURATION:g} s)")
        self.me_fit = measured_windows(rec, self.fit_starts, L)
        self.me_val = measured_windows(rec, self.val_starts, L)

    def predict(self, params, art, starts, measured):
        return replay(self.rec, self.sm, params, starts, WINDOW, art, n_sub=self.n_sub, weights=self.w,
                      measured=measured, skip=SKIP)

    def residual(self, params, art, which="fit"):
        starts, me = (self.fit_starts, self.me_fit) if which == "fit" else (self.val_starts, self.me_val)
        pr = self.predict(params, art, starts, me)
        return (me - pr)[:, SKIP:, :], pr

    def cost(self, params, art, which="fit"):
        r, _ = self.residual(params, art, which)
        mse = (r ** 2).mean(axis=(0, 1))
        return float(r.shape[0] * r.shape[1] * np.log(mse + 1e-300).sum()), mse


def fit_effect(dg, eff, channel):
    """Grid then bounded Brent search of the main parameter on the fit span."""
    lo, hi = eff.bounds
    evals = {}

    def f(v):
        v = float(min(max(v, lo), hi))
        if v not in evals:
            try:
                p, art = eff.apply(dg.params, v, channel)
                evals[v] = dg.cost(p, art, "fit")[0]
            except Exception:  # invalid parameter set: infinitely bad
                evals[v] = np.inf
        return evals[v]

    grid = sorted(eff.grid)
    vals = [f(g) for g in grid]
    i = int(np.argmin(vals))
    a = grid[max(i - 1, 0)]
    b = grid[min(i + 1, len(grid) - 1)]
    if b > a:
        res = minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": (b - a) * 5e-3, "maxiter": 9})
        best = float(res.x) if res.fun <= vals[i] else grid[i]
    else:
        best = grid[i]
    return best, evals[best], len(evals)


def _fit_dict(rec_val, r_val):
    """NRMSE per channel on held-out windows (std of the measured channel over them)."""
    return {c: nrmse(r_val[..., i], rec_val[..., i]) for i, c in enumerate(CHANNELS)}


def _whiteness(r, u_val):
    """Ljung-Box p-value and max residual-input cross-correlation per channel (held-out)."""
    out = {}
    for i, c in enumerate(CHANNELS):
        x = r[..., i]
        out[c] = {"ljung_box_p": ljung_box(x), "max_xcorr_u": cross_correlation(x, u_val)}
    return out


def mismatch_windows(dg, r_base, which_starts, me):
    """Windows whose baseline residual exceeds the noise (and the replay floor) clearly."""
    rows = []
    for i, c in enumerate(CHANNELS):
        e = (r_base[..., i] ** 2).mean(axis=1)  # per window
        floor = np.median(e)
        ratio = e / dg.sigma[i] ** 2
        excess = np.maximum(e - dg.sigma[i] ** 2, 0.0)
        tot = excess.sum()
        if tot <= 0:
            continue
        flagged = np.where((ratio > 4.0) & (e > 2.0 * floor) | (ratio > 25.0))[0]
        # merge contiguous windows
        groups = []
        for k in flagged:
            if groups and k == groups[-1][-1] + 1:
                groups[-1].append(k)
            else:
                groups.append([k])
        for g in groups:
            s0 = which_starts[g[0]]
            s1 = which_starts[g[-1]] + WINDOW - 1
            rows.append({"channel": c, "t_start": float(dg.rec.t[s0]), "t_end": float(dg.rec.t[s1]),
                         "regime": classify_regime(dg.rec, dg.sm, s0, s1),
                         "share": float(excess[g].sum() / tot),
                         "excess_over_noise": float(ratio[g].mean())})
    rows.sort(key=lambda r: -r["share"] * r["excess_over_noise"])
    return rows


def diagnose(rec, params, effect_names=None, fit_fraction=0.6, log=None):
    """Full diagnosis of a recording; returns the report dict (design-page contract) and plot data."""
    t0 = time.perf_counter()
    dg = Diagnosis(rec, params, fit_fraction, log=log)
    say = dg.log
    say(f"diagnose: {rec.duration:.1f} s recording, noise x_p {dg.sigma[0]:.2g} m, p1 {dg.sigma[1]:.3g} Pa, "
        f"p2 {dg.sigma[2]:.3g} Pa, x_v {dg.sigma[3]:.2g} V")
    n_val = (len(dg.val_starts) * (WINDOW - SKIP))
    n_eff = max(n_val * rec.dt / CORR_TIME, 10.0)
    scale = n_eff / n_val  # BIC on the effective sample count

    def held_out(p, art):
        r, pr = dg.residual(p, art, "val")
        mse = (r ** 2).mean(axis=(0, 1))
        loglik = n_eff * np.log(mse / dg.sigma ** 2 + 1e-300).sum()
        return r, pr, mse, loglik

    base_art = SensorArtefacts()
    r_b, pr_b, mse_b, ll_b = held_out(params, base_art)
    dg.base_mse = mse_b
    me_v = dg.me_val[:, SKIP:, :]
    u_val = np.asarray(rec.u)[dg.val_starts[:, None] + np.arange(SKIP, WINDOW)[None, :]]
    base_fit = _fit_dict(me_v, r_b)
    bic_b = bic(ll_b, 0, n_eff)
    say("diagnose: baseline held-out NRMSE " + ", ".join(f"{c} {v:.3g}" for c, v in base_fit.items()))

    # location: residual windows over the whole recording + balance residuals
    r_fit_b, pr_fit_b = dg.residual(params, base_art, "fit")
    all_starts = np.concatenate([dg.fit_starts, dg.val_starts])
    r_all = np.concatenate([r_fit_b, r_b])
    mism = mismatch_windows(dg, r_all, all_starts, None)
    balances = balance_residuals(rec, dg.sm, params)

    cands = []
    for eff in effects_pkg.load(effect_names):
        best = None
        for ch in eff.channels:
            v, c_fit, nev = fit_effect(dg, eff, ch)
            p, art = eff.apply(params, v, ch)
            r, pr, mse, ll = held_out(p, art)
            score = bic(ll, 1, n_eff)
            fit = _fit_dict(me_v, r)
            gain = {c: (base_fit[c] - fit[c]) / base_fit[c] if base_fit[c] > 0 else 0.0 for c in CHANNELS}
            row = {"effect": eff.name, "kind": eff.kind,
                   "params": ({"channel": ch} if ch else {}) | {eff.param: v},
                   "unit": eff.unit, "fit": fit, "score": float(score), "bic_gain": float(bic_b - score),
                   "nrmse_gain": gain, "whiteness": _whiteness(r, u_val), "evaluations": nev,
                   "signature": eff.signature, "separating_test": eff.separating_test,
                   "_r": r, "_pr": pr}
            if best is None or row["score"] < best["score"]:
                best = row
        say(f"diagnose: {eff.name:28s} {eff.param} = {best['params'][eff.param]:.4g} {eff.unit}  "
            f"held-out BIC gain {best['bic_gain']:.1f}, best channel gain {max(best['nrmse_gain'].values()):.1%}")
        cands.append(best)

    verdict, improved_row = _verdict(cands, base_fit, mism, dg, ll_b, n_eff)
    imp_fit = improved_row["fit"] if improved_row else base_fit
    report = {
        "recording": {"source": rec.source, "duration_s": rec.duration, "dt_s": rec.dt,
                      "closed_loop": rec.x_ref is not None},
        "noise": {c: float(s) for c, s in zip(CHANNELS, dg.sigma)},
        "validation": {"t_start": float(rec.t[dg.val_starts[0]]), "t_end": float(rec.t[dg.val_starts[-1] + WINDOW - 1])},
        "fit_span": {"t_start": float(rec.t[0]), "t_end": float(rec.t[dg.fit_starts[-1] + WINDOW - 1])},
        "method": {"window_s": WINDOW * rec.dt, "skip_s": SKIP * rec.dt, "n_eff": n_eff,
                   "detect_nrmse_gain": DETECT_GAIN, "detect_bic": DETECT_BIC},
        "baseline": {"fit": base_fit, "score": float(bic_b), "whiteness": _whiteness(r_b, u_val)},
        "mismatch": mism,
        "balance_residuals": balances["summary"],
        "candidates": [{k: v for k, v in c.items() if not k.startswith("_")} for c in
                       sorted(cands, key=lambda c: c["score"])],
        "verdict": verdict,
        "improved": {"fit": imp_fit, "effect": verdict["effect"]},
        "wall_s": time.perf_counter() - t0,
    }
    plot = {"dg": dg, "r_all": r_all, "all_starts": all_starts, "pr_base": pr_b,
            "pr_imp": improved_row["_pr"] if improved_row else pr_b, "balances": balances}
    say(f"diagnose: verdict {verdict['effect']}: {verdict['statement']}")
    return report, plot


def _verdict(cands, base_fit, mism, dg, ll_b, n_eff):
    def strength(c):
        return max(c["nrmse_gain"].values())

    good = [c for c in cands if strength(c) >= DETECT_GAIN and c["bic_gain"] >= DETECT_BIC]
    ratio = dg.base_mse / dg.sigma ** 2  # held-out baseline MSE over the noise variance, per channel
    significant = bool(np.any(ratio > UNEXPLAINED_RATIO))
    if not good:
        if significant and mism:
            m = mism[0]
            return ({"effect": "unexplained", "params": {},
                     "statement": f"the model misses the recording, most in {m['channel']} ({m['regime']}, "
                                  f"{m['t_start']:.1f}-{m['t_end']:.1f} s, {m['excess_over_noise']:.0f}x the noise "
                                  "variance), and no catalogue effect removes it on held-out data"}, None)
        return ({"effect": "none", "params": {},
                 "statement": "no mismatch beyond noise: no candidate improves the held-out fit of any channel by "
                              f"{DETECT_GAIN:.0%} or more"}, None)
    good.sort(key=lambda c: -c["bic_gain"])
    # sensor artefacts before plant physics: a sensor effect within the tie margin wins
    top = good[0]
    ties = [c for c in good[1:] if c["bic_gain"] >= (1.0 - TIE) * top["bic_gain"] and c["effect"] != top["effect"]]
    sensors = [c for c in [top] + ties if c["kind"] == "sensor"]
    if sensors and top["kind"] != "sensor":
        top, ties = sensors[0], [c for c in [top] + ties if c is not sensors[0]]
    ch = max(top["nrmse_gain"], key=top["nrmse_gain"].get)
    pname = [k for k in top["params"] if k != "channel"][0]
    val = top["params"][pname]
    where = f" on {top['params']['channel']}" if "channel" in top["params"] else ""
    st = (f"{top['effect']}{where}: {pname} = {val:.4g} {top['unit']}; held-out NRMSE of {ch} "
          f"{base_fit[ch]:.3g} -> {top['fit'][ch]:.3g} ({top['nrmse_gain'][ch]:.0%} better)")
    v = {"effect": top["effect"], "params": top["params"], "statement": st, "channel": ch}
    if ties:
        o = ties[0]
        v["ambiguous_with"] = o["effect"]
        v["statement"] = (f"ambiguous between {top['effect']} and {o['effect']} (held-out BIC gain "
                          f"{top['bic_gain']:.0f} vs {o['bic_gain']:.0f}); leading: " + st +
                          f". Separating test: {top['separating_test']}")
    return v, top

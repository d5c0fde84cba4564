"""Time-domain diagnosis: baseline replay, mismatch location, candidate fits, ranking, verdict.

Fit span = the first ``fit_fraction`` of the recording, validation = the rest
(a different excitation in the generator's recordings). Costs are the
concentrated Gaussian log-likelihood of the windowed replay residuals with one
variance per window and channel, sum_w sum_c n_w log(MSE_wc) (robust to the
few windows where the replay itself is ill-conditioned, e.g. at stick-slip);
the held-out score adds a BIC penalty k log(n_eff).

Speed: the main parameter of each effect is fitted by a batched grid (all grid
values replayed in one parallel kernel call) and two batched bracket
refinements plus a parabolic step, on at most ``MAX_FIT_WINDOWS`` windows of
the fit span; all candidates' held-out replays run in one call.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from . import effects as effects_pkg
from .ranking import bic, cross_correlation, ljung_box, nrmse
from .replay import (CHANNELS, SensorArtefacts, Smoothed, _to_measured, measured_windows, replay, replay_kernel,
                     replay_many, start_states)
from .residuals import balance_residuals, classify_regime, noise_levels

WINDOW = 500  # samples per shooting window
SKIP = 20  # samples skipped after each re-initialisation
MIN_DURATION = 4.0  # s
DETECT_GAIN = 0.15  # relative held-out NRMSE improvement of a channel needed to name an effect
DETECT_BIC = 50.0  # held-out BIC improvement needed
DETECT_WINDOWS = 0.3  # share of held-out windows whose MSE of that channel improves by 10 % or more
TIE = 0.15  # candidates within this fraction of the best improvement are a tie
# "significant mismatch" relative to the replay's own error floor on clean data:
UNEXPLAINED_MEDIAN = 4.0  # median over windows of MSE / noise variance (clean data: ~1)
UNEXPLAINED_Q75 = 25.0  # 75th percentile over windows of MSE / (noise variance + replay floor)
CORR_TIME = 0.02  # s, residual decorrelation time assumed for n_eff
MAX_FIT_WINDOWS = 12  # fit-span windows used to fit a candidate (evenly spread)
INNOVATION_STEP = 4  # one-step-ahead innovations on every 4th held-out sample
START_SHIFT = 200  # samples: a window start moves forward by up to this to the quietest sample


def quiet_starts(sm, starts, ends, shift=None):
    """Move each window start forward (by < ``shift`` samples, staying within ``ends``) to the sample
    where the spool and the chamber pressures change least (normalised |x_v'| + |p1'| + |p2'|): a start
    inside a fast command swing gets poor start states (pressures, spool rate) that the replay
    integrates into a position offset over the whole window."""
    shift = START_SHIFT if shift is None else shift
    q = np.zeros_like(sm.x_v_d)
    for sig in (sm.x_v_d, np.gradient(sm.p1), np.gradient(sm.p2)):
        q += np.abs(sig) / (np.median(np.abs(sig)) + 1e-300)
    out = []
    for s, e in zip(starts, ends):
        k = int(min(shift, e - s - WINDOW + 1))
        out.append(s + int(np.argmin(q[s:s + k])) if k > 1 else s)
    return np.asarray(out, dtype=np.int64)


class Diagnosis:
    """Holds a recording, its smoothed signals, windows and noise levels."""

    def __init__(self, rec, params, fit_fraction=0.6, n_sub=1, log=None, refine_fit=False, quiet=True):
        self.rec, self.params, self.n_sub, self.refine_fit = rec, params, n_sub, refine_fit
        self.log = log or (lambda msg: print(msg, file=sys.stderr))
        self.sm = Smoothed(rec)
        self.sigma = noise_levels(rec)
        self.w = 1.0 / self.sigma
        L = WINDOW
        n = rec.n
        self.n_fit = int(fit_fraction * n)
        self.fit_starts = np.arange(0, self.n_fit - L + 1, L)
        self.val_starts = np.arange(self.n_fit, n - L + 1, L)
        if quiet:
            self.fit_starts = quiet_starts(self.sm, self.fit_starts, np.minimum(self.fit_starts + 2 * L, self.n_fit))
            self.val_starts = quiet_starts(self.sm, self.val_starts, np.minimum(self.val_starts + 2 * L, n))
        if len(self.fit_starts) < 2 or len(self.val_starts) < 2:
            raise ValueError(f"recording is {rec.duration:.2f} s: too short for fit and validation "
                             f"(needs at least {MIN_DURATION:g} s)")
        self.me_fit = measured_windows(rec, self.fit_starts, L)
        self.me_val = measured_windows(rec, self.val_starts, L)
        nf = len(self.fit_starts)
        sel = np.unique(np.round(np.linspace(0, nf - 1, min(nf, MAX_FIT_WINDOWS))).astype(int))
        self.fit_sel = self.fit_starts[sel]
        self.me_fit_sel = self.me_fit[sel]
        self.evaluations = 0

    def predict(self, params, art, starts, measured):
        return replay(self.rec, self.sm, params, starts, WINDOW, art, n_sub=self.n_sub, weights=self.w,
                      measured=measured, skip=SKIP)

    def residual(self, params, art, which="fit"):
        starts, me = (self.fit_starts, self.me_fit) if which == "fit" else (self.val_starts, self.me_val)
        pr = self.predict(params, art, starts, me)
        return (me - pr)[:, SKIP:, :], pr

    def replay_cases(self, cases, starts, me, refine=True, infos=None):
        """Predictions of several (params, artefacts) cases on the windows ``starts`` (batched)."""
        self.evaluations += len(cases)
        return replay_many(self.rec, self.sm, cases, starts, WINDOW, n_sub=self.n_sub,
                           weights=self.w if refine else None, measured=me if refine else None, skip=SKIP,
                           infos=infos)

    def window_mse(self, pr, me):
        """MSE per window and channel (after the re-initialisation skip)."""
        return ((me - pr)[:, SKIP:, :] ** 2).mean(axis=1)

    def fit_costs(self, cases):
        """Per-window concentrated log-likelihood sum_w sum_c n log(MSE_wc) on the fit windows."""
        prs = self.replay_cases(cases, self.fit_sel, self.me_fit_sel, refine=self.refine_fit)
        out = []
        for pr in prs:
            e = self.window_mse(pr, self.me_fit_sel)
            c = float((WINDOW - SKIP) * np.log(e / self.sigma ** 2 + 1e-12).sum())
            out.append(c if np.isfinite(c) else np.inf)
        return out

    def cost(self, params, art, which="fit"):
        r, _ = self.residual(params, art, which)
        mse = (r ** 2).mean(axis=(0, 1))
        return float(r.shape[0] * r.shape[1] * np.log(mse + 1e-300).sum()), mse


def fit_effect(dg, eff, channel):
    """Batched grid, two batched bracket refinements and a parabolic step for the main parameter
    (on the fit span). Returns (value, cost, evaluations)."""
    lo, hi = eff.bounds
    evals = {}

    def batch(vals):
        vals = [float(min(max(v, lo), hi)) for v in vals]
        vals = [v for v in dict.fromkeys(vals) if v not in evals]
        cases, ok = [], []
        for v in vals:
            try:
                cases.append(eff.apply(dg.params, v, channel))
                ok.append(v)
            except Exception:  # invalid parameter set: infinitely bad
                evals[v] = np.inf
        if cases:
            try:
                cs = dg.fit_costs(cases)
            except Exception:
                cs = [np.inf] * len(cases)
            evals.update(zip(ok, cs))

    batch(sorted(eff.grid))
    for fracs in ((0.25, 0.5), (0.5,)):
        # points on both sides of the best value, between it and its evaluated neighbours
        xs = sorted(evals)
        i = int(np.argmin([evals[x] for x in xs]))
        m, a, b = xs[i], xs[max(i - 1, 0)], xs[min(i + 1, len(xs) - 1)]
        batch([m - f * (m - a) for f in fracs if m > a] + [m + f * (b - m) for f in fracs if b > m])
    xs = sorted(evals)
    i = int(np.argmin([evals[x] for x in xs]))
    if 0 < i < len(xs) - 1 and all(np.isfinite(evals[x]) for x in xs[i - 1:i + 2]):
        x0, x1, x2 = xs[i - 1:i + 2]
        f0, f1, f2 = (evals[x] for x in (x0, x1, x2))
        den = (x1 - x0) * (f1 - f2) - (x1 - x2) * (f1 - f0)
        if abs(den) > 0:
            xp = x1 - 0.5 * ((x1 - x0) ** 2 * (f1 - f2) - (x1 - x2) ** 2 * (f1 - f0)) / den
            if x0 < xp < x2:
                batch([xp])
    best = min(evals, key=evals.get)
    return best, evals[best], len(evals)


def _fit_dict(rec_val, r_val):
    """NRMSE per channel on held-out windows (std of the measured channel over them)."""
    return {c: nrmse(r_val[..., i], rec_val[..., i]) for i, c in enumerate(CHANNELS)}


def one_step_innovations(dg, params, art, idx):
    """One-step-ahead innovations y_k - y_hat(k | k-1) at samples ``idx``: the model advanced one
    sample from the state estimated at k-1 (smoothed signals, bristle observer). Array (len(idx), 4)."""
    s = np.ascontiguousarray(np.asarray(idx) - 1, dtype=np.int64)
    y0 = start_states(dg.sm, params, s, art)
    out = np.zeros((len(s), 2, 4))
    replay_kernel(params.to_array(), np.ascontiguousarray(dg.rec.u, float), s, 2, np.ascontiguousarray(y0),
                  float(dg.rec.dt), int(dg.n_sub), out)
    out = _to_measured(out, dg.rec, dg.sm, s, art)
    meas = np.stack([dg.rec.x_p, dg.rec.p1, dg.rec.p2, dg.rec.x_v], axis=1)[np.asarray(idx)]
    return meas - out[:, 1, :]


def _whiteness(r, u_val, innov=None, u_innov=None):
    """Per channel: Ljung-Box p-value and max |cross-correlation| with u of the one-step-ahead
    innovations (``one_step``) and of the held-out window-replay residual (``replay``)."""
    out = {}
    for i, c in enumerate(CHANNELS):
        d = {"ljung_box_p": ljung_box(r[..., i]), "max_xcorr_u": cross_correlation(r[..., i], u_val)}
        if innov is not None:
            x = innov[:, i]
            d = {"one_step": {"ljung_box_p": ljung_box(x, decimate=1),
                              "max_xcorr_u": cross_correlation(x, u_innov, max_lag=25)},
                 "replay": d, "ljung_box_p": ljung_box(x, decimate=1),
                 "max_xcorr_u": cross_correlation(x, u_innov, max_lag=25)}
        out[c] = d
    return out


def mismatch_windows(dg, r_base, which_starts, me, floor=None):
    """Windows whose baseline residual exceeds the noise plus the replay's own floor clearly."""
    rows = []
    for i, c in enumerate(CHANNELS):
        e = (r_base[..., i] ** 2).mean(axis=1)  # per window
        med = np.median(e)
        fl = floor[:, i] if floor is not None else 0.0
        ratio = e / (dg.sigma[i] ** 2 + fl)
        excess = np.maximum(e - dg.sigma[i] ** 2 - fl, 0.0)
        tot = excess.sum()
        if tot <= 0:
            continue
        uniform = np.median(e / dg.sigma[i] ** 2) > UNEXPLAINED_MEDIAN  # the whole recording misfits
        flagged = np.where((ratio > 4.0) & ((e > 2.0 * med) | uniform) | (ratio > 25.0))[0]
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


def diagnose(rec, params, effect_names=None, fit_fraction=0.6, log=None, refine_fit=False):
    """Full diagnosis of a recording; returns the report dict (design-page contract) and plot data."""
    t0 = time.perf_counter()
    dg = Diagnosis(rec, params, fit_fraction, log=log, refine_fit=refine_fit)
    say = dg.log
    say(f"diagnose: {rec.duration:.1f} s recording, noise x_p {dg.sigma[0]:.2g} m, p1 {dg.sigma[1]:.3g} Pa, "
        f"p2 {dg.sigma[2]:.3g} Pa, x_v {dg.sigma[3]:.2g} V")
    nwv = len(dg.val_starts)
    n_val = nwv * (WINDOW - SKIP)
    n_eff = max(n_val * rec.dt / CORR_TIME, 10.0)
    me_v = dg.me_val[:, SKIP:, :]
    u_val = np.asarray(rec.u)[dg.val_starts[:, None] + np.arange(SKIP, WINDOW)[None, :]]
    innov_idx = np.arange(dg.val_starts[0] + 1, dg.val_starts[-1] + WINDOW, INNOVATION_STEP)
    u_innov = np.asarray(rec.u)[innov_idx - 1]

    def loglik(e):
        """sum_w sum_c n_eff_w log(MSE_wc / sigma_c^2) on the held-out windows."""
        return float(n_eff / nwv * np.log(e / dg.sigma ** 2 + 1e-12).sum())

    # baseline on every window (fit span and held-out) in one batched call, with the replay floor
    base_art = SensorArtefacts()
    all_starts = np.concatenate([dg.fit_starts, dg.val_starts])
    me_all = np.concatenate([dg.me_fit, dg.me_val])
    info = [{}]
    pr_all = dg.replay_cases([(params, base_art)], all_starts, me_all, infos=info)[0]
    nf = len(dg.fit_starts)
    r_all = (me_all - pr_all)[:, SKIP:, :]
    e_all = (r_all ** 2).mean(axis=1)
    floor_all = info[0]["floor"]
    pr_b, r_b = pr_all[nf:], r_all[nf:]
    e_b = e_all[nf:]
    dg.base_mse = (r_b ** 2).mean(axis=(0, 1))
    dg.base_window_ratio = e_all / dg.sigma ** 2
    dg.base_floor_ratio = e_all / (dg.sigma ** 2 + floor_all)
    ll_b = loglik(e_b)
    base_fit = _fit_dict(me_v, r_b)
    bic_b = bic(ll_b, 0, n_eff)
    say("diagnose: baseline held-out NRMSE " + ", ".join(f"{c} {v:.3g}" for c, v in base_fit.items()))
    mism = mismatch_windows(dg, r_all, all_starts, None, floor_all)
    balances = balance_residuals(rec, dg.sm, params)
    innov_b = one_step_innovations(dg, params, base_art, innov_idx)

    # fit every candidate (and sub-variant) on the fit span
    fitted = []
    for eff in effects_pkg.load(effect_names):
        for ch in eff.channels:
            v, c_fit, nev = fit_effect(dg, eff, ch)
            fitted.append((eff, ch, v, nev))
    # held-out replays of all fitted candidates in one batched call
    cases = [eff.apply(params, v, ch) for eff, ch, v, _ in fitted]
    prs = dg.replay_cases(cases, dg.val_starts, dg.me_val) if cases else []
    cands = {}
    for (eff, ch, v, nev), (p, art), pr in zip(fitted, cases, prs):
        r = (dg.me_val - pr)[:, SKIP:, :]
        e = (r ** 2).mean(axis=1)
        score = bic(loglik(e), 1, n_eff)
        fit = _fit_dict(me_v, r)
        gain = {c: (base_fit[c] - fit[c]) / base_fit[c] if base_fit[c] > 0 else 0.0 for c in CHANNELS}
        improved = {c: float(np.mean(e[:, i] < 0.9 * e_b[:, i])) for i, c in enumerate(CHANNELS)}
        innov = one_step_innovations(dg, p, art, innov_idx)
        row = {"effect": eff.name, "kind": eff.kind,
               "params": ({"channel": ch} if ch else {}) | {eff.param: v},
               "unit": eff.unit, "fit": fit, "score": float(score), "bic_gain": float(bic_b - score),
               "nrmse_gain": gain, "windows_improved": improved,
               "whiteness": _whiteness(r, u_val, innov, u_innov), "evaluations": nev,
               "signature": eff.signature, "separating_test": eff.separating_test,
               "_r": r, "_pr": pr}
        best = cands.get(eff.name)
        if best is None or row["score"] < best["score"]:
            cands[eff.name] = row
    cands = list(cands.values())
    for c in cands:
        say(f"diagnose: {c['effect']:28s} {list(c['params'])[-1]} = {list(c['params'].values())[-1]:.4g} {c['unit']}  "
            f"held-out BIC gain {c['bic_gain']:.1f}, best channel gain {max(c['nrmse_gain'].values()):.1%}")

    verdict, improved_row = _verdict(cands, base_fit, mism, dg, ll_b, n_eff)
    imp_fit = improved_row["fit"] if improved_row else base_fit
    report = {
        "recording": {"source": rec.source, "duration_s": rec.duration, "dt_s": rec.dt,
                      "closed_loop": rec.x_ref is not None},
        "noise": {c: float(s) for c, s in zip(CHANNELS, dg.sigma)},
        "validation": {"t_start": float(rec.t[dg.val_starts[0]]), "t_end": float(rec.t[dg.val_starts[-1] + WINDOW - 1])},
        "fit_span": {"t_start": float(rec.t[0]), "t_end": float(rec.t[dg.fit_starts[-1] + WINDOW - 1])},
        "method": {"window_s": WINDOW * rec.dt, "skip_s": SKIP * rec.dt, "n_eff": n_eff,
                   "fit_windows": int(len(dg.fit_sel)), "replay_evaluations": int(dg.evaluations),
                   "detect_nrmse_gain": DETECT_GAIN, "detect_bic": DETECT_BIC, "detect_windows": DETECT_WINDOWS,
                   "unexplained_median_ratio": UNEXPLAINED_MEDIAN, "unexplained_q75_floor_ratio": UNEXPLAINED_Q75},
        "replay_floor": {c: {"median_window_mse_over_noise": float(np.median(dg.base_window_ratio[:, i])),
                             "q75_window_mse_over_noise_and_floor": float(np.quantile(dg.base_floor_ratio[:, i], 0.75)),
                             "max_window_mse_over_noise": float(dg.base_window_ratio[:, i].max())}
                         for i, c in enumerate(CHANNELS)},
        "baseline": {"fit": base_fit, "score": float(bic_b),
                     "whiteness": _whiteness(r_b, u_val, innov_b, u_innov)},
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

    def consistent(c):
        ch = max(c["nrmse_gain"], key=c["nrmse_gain"].get)
        return c["windows_improved"][ch] >= DETECT_WINDOWS

    good = [c for c in cands if strength(c) >= DETECT_GAIN and c["bic_gain"] >= DETECT_BIC and consistent(c)]
    # significant relative to the replay's own floor: the typical window (median) well above the noise,
    # or a quarter of the windows far above noise plus the floor the replay shows under start-state error
    med = np.median(dg.base_window_ratio, axis=0)
    q75 = np.quantile(dg.base_floor_ratio, 0.75, axis=0)
    significant = bool(np.any(med > UNEXPLAINED_MEDIAN) or np.any(q75 > UNEXPLAINED_Q75))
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

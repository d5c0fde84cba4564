"""The measured supply pressure ``p_s`` (an optional recording column): the direct test of the supply
effects.

Through the chambers a supply ripple is nearly invisible with the thesis' soft oil (the chambers
integrate it: :mod:`.effects.supply_pressure_ripple`, whose separating test is "measure p_s"), and a
supply drop looks like a valve asymmetry or a flow-gain error. With ``p_s`` recorded neither needs
inference. ``p_s`` is regressed, on the fit span, on

- the baseline: a constant (the supply's level: a recalibration of ``supply_pressure``, reported as
  such) and the sensors' mains hum where the chamber pressures carry one (same frequency), else a
  50 or 60 Hz line of p_s's own where one is significant (lines within 0.5 Hz of 50 and 60 Hz are
  never taken for a pump ripple);
- ``supply_pressure_drop``: plus the flow drawn, ``Cv |x_v| sqrt(Ps - p)`` of the chamber the spool
  connects to supply (:func:`..model.plant.valve_flows`: the supply sags by ``droop`` times it);
- ``supply_pressure_ripple``: plus the strongest line between ``F_MIN`` and ``F_MAX`` (periodogram
  peaks, each refined on the exact two-column fit).

Each is judged as the balances' candidates are (:mod:`.verdict`): on the validation span with the fit
span's coefficients (the level re-fitted there, as a calibration is), a held-out chi-square gain over
``p_s``'s own white noise of at least ``SIGNIFICANT_GAIN``, a parameter distinguishable from zero,
and what it leaves white at the noise level (block ratio at most ``EXPLAINED_RATIO``).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar

from .effects.supply_pressure_ripple import A_MAX, F_MAX, F_MIN
from .noise import white_noise_std
from .result import NamedEffect, Verdict
from .statistics import channel_statistics
from .thresholds import EXPLAINED_RATIO, SIGNIFICANT_GAIN

PEAKS = 10  # periodogram peaks refined as ripple candidates
MAINS = (50.0, 60.0)  # Hz: a line here is mains hum on the sensor, never taken for a pump ripple


def _flow_drawn(params, x_v, p1, p2):
    """Flow the spool draws from the supply [m^3/s]: Cv |x_v| sqrt(Ps - p) of the supplied chamber."""
    p = np.where(x_v >= 0.0, p1, p2)
    return params["Cv"] * np.abs(x_v) * np.sqrt(np.maximum(params["supply_pressure"] - p, 0.0))


def _lsq(X, y):
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return coef, y - X @ coef


class SupplyTest:
    """``p_s`` of one recording split into fit and validation spans (``n_fit`` samples first)."""

    def __init__(self, rec, params, n_fit: int, hum_frequency: float | None):
        self.t = np.asarray(rec.t, float)
        self.y = np.asarray(rec.p_s, float)
        self.n_fit = int(n_fit)
        self.q = _flow_drawn(params, np.asarray(rec.x_v, float), np.asarray(rec.p1, float),
                             np.asarray(rec.p2, float))
        self.sigma = max(white_noise_std(self.y), 1e-9)
        self.fit = slice(0, self.n_fit)
        self.val = slice(self.n_fit, self.y.size)
        self.hum_frequency = hum_frequency or self._own_hum()

    def _own_hum(self):
        """Mains hum on the p_s sensor alone (the chambers showed none): a 50 or 60 Hz line (refined
        within 0.2 Hz) that reaches ``SIGNIFICANT_GAIN`` on the fit span, else None."""
        tf, yf = self.t[self.fit], self.y[self.fit] - np.mean(self.y[self.fit])
        best, gain = None, SIGNIFICANT_GAIN
        for mains in MAINS:
            def cost(fr):
                return float(np.sum(_lsq(np.stack(self._line(tf, fr), axis=1), yf)[1] ** 2))
            o = minimize_scalar(cost, bounds=(mains - 0.2, mains + 0.2), method="bounded", options={"xatol": 1e-4})
            g = (float(yf @ yf) - o.fun) / self.sigma ** 2
            if g > gain:
                best, gain = float(o.x), g
        return best

    def _base_columns(self, s):
        cols = [np.ones(self.t[s].size)]
        if self.hum_frequency:
            w = 2.0 * np.pi * self.hum_frequency
            cols += [np.sin(w * self.t[s]), np.cos(w * self.t[s])]
        return cols

    @staticmethod
    def _line(t, f):
        w = 2.0 * np.pi * f
        return [np.sin(w * t), np.cos(w * t)]

    def _fit_span_lsq(self, extra):
        s = self.fit
        X = np.stack(self._base_columns(s) + extra, axis=1)
        coef, r = _lsq(X, self.y[s])
        return coef, r

    def _heldout(self, fixed):
        """Validation-span residuals of the baseline (level and hum re-fitted) and with ``fixed`` (the
        candidate's fit-span prediction) subtracted first."""
        s = self.val
        X = np.stack(self._base_columns(s), axis=1)
        _, r0 = _lsq(X, self.y[s])
        _, r1 = _lsq(X, self.y[s] - fixed)
        return r0, r1

    def baseline(self) -> dict:
        """The supply without droop or ripple: its level [Pa], the fit span's rms [Pa] and the held-out block ratio."""
        coef, r = self._fit_span_lsq([])
        _, rv = self._heldout(np.zeros(self.y[self.val].size))
        st = channel_statistics(rv, self.sigma)
        return {"level_pa": float(coef[0]), "fit_rms_pa": float(np.sqrt(np.mean(r ** 2))),
                "heldout_block_ratio": st["block_ratio"]}

    def droop(self) -> dict:
        """The supply's droop with the valve's flow fitted and judged on held-out data (``supply_droop`` [Pa s/m^3])."""
        coef, r = self._fit_span_lsq([self.q[self.fit]])
        c = float(coef[-1])
        X = np.stack(self._base_columns(self.fit) + [self.q[self.fit]], axis=1)
        cov = np.linalg.pinv(X.T @ X) * float(np.mean(r ** 2))
        se = float(np.sqrt(cov[-1, -1]))
        r0, r1 = self._heldout(c * self.q[self.val])
        return self._judged("supply_pressure_drop", {"supply_droop": -c}, {"supply_droop": [-c - 1.96 * se, -c + 1.96 * se]},
                            r0, r1)

    def ripple(self) -> dict:
        """The supply's ripple, its frequency from the fit span's spectrum, fitted and judged on held-out data."""
        _, r = self._fit_span_lsq([])
        n = r.size
        nfft = 4 * n
        spec = np.abs(np.fft.rfft(r, nfft)) ** 2
        f = np.fft.rfftfreq(nfft, float(np.median(np.diff(self.t))))
        band = (f >= F_MIN) & (f <= F_MAX)
        for h in MAINS + ((self.hum_frequency,) if self.hum_frequency else ()):  # a mains line is the sensors'
            band &= np.abs(f - h) > 0.5
        peaks = np.flatnonzero(band[1:-1] & (spec[1:-1] >= spec[:-2]) & (spec[1:-1] >= spec[2:])) + 1
        if peaks.size == 0:
            return {"effect": "supply_pressure_ripple", "explains": False, "heldout_chi2_gain": 0.0,
                    "why_not": "no line in the searched band", "params": {}}
        peaks = peaks[np.argsort(spec[peaks])[::-1][:PEAKS]]
        tf = self.t[self.fit]
        df = f[1] - f[0]

        def cost(fr):
            return float(np.sum(self._fit_span_lsq(self._line(tf, fr))[1] ** 2))

        best = min((minimize_scalar(cost, bounds=(f[p] - 2 * df, f[p] + 2 * df), method="bounded",
                                    options={"xatol": 1e-4}) for p in peaks), key=lambda o: o.fun)
        fr = float(best.x)
        coef, _ = self._fit_span_lsq(self._line(tf, fr))
        a, b = float(coef[-2]), float(coef[-1])
        amp, phase = float(np.hypot(a, b)), float(np.arctan2(b, a))  # a sin + b cos = amp sin(w t + phase)
        se = self.sigma * np.sqrt(2.0 / tf.size)  # amplitude standard error of a line in white noise
        pred = sum(c * col for c, col in zip((a, b), self._line(self.t[self.val], fr)))
        r0, r1 = self._heldout(pred)
        return self._judged("supply_pressure_ripple",
                            {"amplitude": amp, "frequency": fr, "phase": phase},
                            {"amplitude": [amp - 1.96 * se, amp + 1.96 * se]}, r0, r1,
                            too_large=amp > A_MAX)

    def _judged(self, effect, params, ci, r0, r1, too_large=False) -> dict:
        gain = float((r0 @ r0 - r1 @ r1) / self.sigma ** 2)
        st = channel_statistics(r1, self.sigma)
        main = next(iter(params))
        lo, hi = ci[main]
        why = ""
        if gain < SIGNIFICANT_GAIN:
            why = f"held-out gain {gain:.0f} on p_s is not significant"
        elif lo <= 0.0 <= hi:
            why = f"its {main} is not distinguishable from 0 (95 % {lo:.3g} .. {hi:.3g})"
        elif st["block_ratio"] > EXPLAINED_RATIO:
            why = f"leaves structure in p_s (block ratio {st['block_ratio']:.2f})"
        elif effect == "supply_pressure_drop" and params[main] < 0.0:
            why = "p_s rises with the flow drawn: not a supply drop"
        elif too_large:
            why = f"its amplitude {params[main]:.3g} Pa is beyond a pump ripple's (> {A_MAX:g} Pa)"
        return {"effect": effect, "params": params, "ci95": ci, "heldout_chi2_gain": gain,
                "block_ratio_after": st["block_ratio"], "explains": not why, "why_not": why}


def analyse_supply(rec, params, n_fit: int, hum_frequency: float | None) -> dict | None:
    """The direct supply test of a recording with ``p_s`` (None without): the baseline (level, noise),
    both candidates judged, and ``named``: the explaining candidate with the larger held-out gain."""
    if getattr(rec, "p_s", None) is None:
        return None
    st = SupplyTest(rec, params, n_fit, hum_frequency)
    base = st.baseline()
    cands = [st.droop(), st.ripple()]
    good = sorted((c for c in cands if c["explains"]), key=lambda c: -c["heldout_chi2_gain"])
    return {"noise_pa": st.sigma, "level": {"nominal": float(params["supply_pressure"]), "fitted": base["level_pa"]},
            "baseline_block_ratio": base["heldout_block_ratio"], "candidates": cands,
            "named": good[0] if good else None}


def supply_verdict(supply: dict) -> Verdict:
    """The verdict of a supply effect named from the measured ``p_s`` (``supply["named"]``)."""
    c = supply["named"]
    parts = ", ".join(f"{k} = {v:.4g}" for k, v in c["params"].items())
    st = (f"{c['effect']} measured on the recorded supply pressure p_s: {parts}; held-out chi-square "
          f"gain {c['heldout_chi2_gain']:.0f} on p_s, block ratio {supply['baseline_block_ratio']:.2f} -> "
          f"{c['block_ratio_after']:.2f} (white at p_s's noise, {supply['noise_pa']:.3g} Pa)")
    return Verdict(c["effect"], dict(c["params"]), st, channel="p_s", separating_test="none needed: p_s is measured",
                   evidence={"heldout_chi2_gain": c["heldout_chi2_gain"],
                             "block_ratio_before": {"p_s": supply["baseline_block_ratio"]},
                             "block_ratio_after": {"p_s": c["block_ratio_after"]}},
                   effects=[NamedEffect(c["effect"], dict(c["params"]), st, c["heldout_chi2_gain"])])

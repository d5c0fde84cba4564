"""Frequency-domain diagnosis of valve Bode data (x_v over u): first- or second-order model, missing delay.

Residuals per frequency in gain (dB) and phase (deg); fit on every other
frequency, validate on the rest. Candidates: valve_transport_delay (the model
times exp(-s d)) and, as its rival, an extra lag (time constant re-fitted)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from .ranking import bic, nrmse


def model_response(omega, params, valve_model, delay=0.0, extra_lag=0.0):
    """Complex response of the valve model at omega [rad/s]."""
    s = 1j * omega
    tau, taud = params["tau"], params["tau_d"]
    if valve_model == "first-order":
        g = 1.0 / (tau * s + 1.0)
    else:
        g = 1.0 / ((tau * s + 1.0) * (taud * s + 1.0))
    return g * np.exp(-s * delay) / (extra_lag * s + 1.0)


def _res(bd, g):
    gain = 20 * np.log10(np.abs(g))
    ph = np.degrees(np.unwrap(np.angle(g)))
    return bd.gain_db - gain, bd.phase_deg - ph


@dataclass
class BodeDiagnosis:
    """The result of :func:`diagnose_bode`: ``to_json()`` is the report (same fields as the
    time-domain one, frequency in place of time), ``plot(out_dir)`` writes ``bode.png``."""

    report: dict
    data: object = field(repr=False, default=None)  # the BodeData measured
    params: object = field(repr=False, default=None)  # the PlantParameters of the model

    @property
    def verdict(self) -> dict:
        """The report's verdict (``effect``, ``params``, ``statement``)."""
        return self.report["verdict"]

    def to_json(self) -> dict:
        """The report as JSON-ready dicts (``bode_report.json``)."""
        return self.report

    def plot(self, out_dir: str) -> list:
        """``bode.png`` in ``out_dir``: measured, baseline and improved model, and the phase residual."""
        return [plot_bode(out_dir, self.report, {"bd": self.data, "params": self.params})]


def diagnose_bode(bd, params, valve_model="first-order", log=print) -> BodeDiagnosis:
    """Diagnosis of valve Bode data against the valve model.

    Parameters
    ----------
    bd : BodeData
        Frequencies [Hz], gain [dB] and phase [deg] (:func:`hydraulic_ros.recording.read_bode`).
    params : PlantParameters
        The model (its ``tau``, ``tau_d``).
    valve_model : str
        ``first-order`` or ``second-order``.
    log : callable
        Progress sink.

    Returns
    -------
    BodeDiagnosis
        Fit on every other frequency, validated on the others; candidates: a transport delay and an
        extra lag.
    """
    w = bd.omega
    f = bd.f_hz
    fit_i = np.arange(0, len(f), 2)
    val_i = np.arange(1, len(f), 2)
    s_ph = max(float(np.std(np.diff(bd.phase_deg[f > 5], 2))) / np.sqrt(6), 0.5)
    s_g = max(float(np.std(np.diff(bd.gain_db[f > 5], 2))) / np.sqrt(6), 0.05)

    def sse(g, idx):
        rg, rp = _res(bd, g)
        return float(np.sum((rg[idx] / s_g) ** 2 + (rp[idx] / s_ph) ** 2))

    def fitd(g, idx):
        rg, rp = _res(bd, g)
        return {"phase_deg": nrmse(rp[idx], bd.phase_deg[idx]), "gain_db": nrmse(rg[idx], bd.gain_db[idx])}

    g = model_response(w, params, valve_model)
    base = fitd(g, val_i)
    rg, rp = _res(bd, g)
    n = len(val_i)
    bic_b = bic(sse(g, val_i), 0, n)
    log(f"diagnose --bode: {len(f)} frequencies, {valve_model} model, baseline held-out NRMSE phase {base['phase_deg']:.3g}")
    hi = f >= np.median(f[f > 1]) if np.any(f > 1) else f >= np.median(f)
    mism = []
    for ch, r, sg in (("phase_deg", rp, s_ph), ("gain_db", rg, s_g)):
        e = r ** 2
        tot = e.sum()
        for name, mask in (("high frequencies", hi), ("low frequencies", ~hi)):
            if tot > 0 and mask.any() and np.sqrt(e[mask].mean()) > 3 * sg:
                mism.append({"channel": ch, "f_start_hz": float(f[mask].min()), "f_end_hz": float(f[mask].max()),
                             "regime": name, "share": float(e[mask].sum() / tot),
                             "rms": float(np.sqrt(e[mask].mean()))})
    mism.sort(key=lambda m: -m["share"] * m["rms"])
    cands = []
    for name, key, hi_b in (("valve_transport_delay", "delay", 5e-3), ("valve_extra_lag", "time_constant", 5e-3)):
        def cost(x, key=key):
            gg = model_response(w, params, valve_model, **({"delay": x} if key == "delay" else {"extra_lag": x}))
            return sse(gg, fit_i)
        r = minimize_scalar(cost, bounds=(0.0, hi_b), method="bounded", options={"xatol": 1e-7})
        x = float(r.x)
        gg = model_response(w, params, valve_model, **({"delay": x} if key == "delay" else {"extra_lag": x}))
        fv = fitd(gg, val_i)
        sc = bic(sse(gg, val_i), 1, n)
        cands.append({"effect": name, "params": {key: x}, "unit": "s", "fit": fv, "score": sc, "bic_gain": bic_b - sc,
                      "nrmse_gain": {c: (base[c] - fv[c]) / base[c] for c in base}})
        log(f"diagnose --bode: {name} {key} = {x * 1e3:.3f} ms, held-out phase NRMSE {fv['phase_deg']:.3g}")
    cands.sort(key=lambda c: c["score"])
    top = cands[0]
    if top["nrmse_gain"]["phase_deg"] >= 0.15 and top["bic_gain"] > 10:
        p = list(top["params"].items())[0]
        st = (f"{top['effect']}: {p[0]} = {p[1] * 1e3:.3f} ms; the mismatch is in the phase at high frequencies; "
              f"held-out phase NRMSE {base['phase_deg']:.3g} -> {top['fit']['phase_deg']:.3g}")
        verdict = {"effect": top["effect"], "params": top["params"], "statement": st}
        imp = top["fit"]
    else:
        verdict = {"effect": "none", "params": {}, "statement": "the valve model fits the Bode data within the scatter"}
        imp = base
    return BodeDiagnosis({
        "bode": {"source": bd.source if hasattr(bd, "source") else "", "valve_model": valve_model,
                 "tau_s": params["tau"], "tau_d_s": params["tau_d"]},
        "validation": {"f_start_hz": float(f[val_i].min()), "f_end_hz": float(f[val_i].max()),
                       "f_hz": [float(x) for x in f[val_i]]},
        "baseline": {"fit": base, "score": bic_b},
        "mismatch": mism,
        "candidates": cands,
        "verdict": verdict,
        "improved": {"fit": imp, "effect": verdict["effect"]},
    }, data=bd, params=params)


def plot_bode(out_dir, rep, plot) -> str:
    """bode.png: measured vs baseline vs improved model, and the phase residual."""
    import os

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    bd, params, vm = plot["bd"], plot["params"], rep["bode"]["valve_model"]
    w, f = bd.omega, bd.f_hz
    g0 = model_response(w, params, vm)
    v = rep["verdict"]
    kw = {}
    if v["effect"] == "valve_transport_delay":
        kw = {"delay": v["params"]["delay"]}
    elif v["effect"] == "valve_extra_lag":
        kw = {"extra_lag": v["params"]["time_constant"]}
    g1 = model_response(w, params, vm, **kw)
    fig, axs = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    axs[0].semilogx(f, bd.gain_db, "ko", ms=3, label="measured")
    axs[0].semilogx(f, 20 * np.log10(abs(g0)), label="baseline")
    axs[0].semilogx(f, 20 * np.log10(abs(g1)), "--", label="improved")
    axs[0].set_ylabel("gain [dB]")
    axs[0].legend()
    axs[1].semilogx(f, bd.phase_deg, "ko", ms=3)
    axs[1].semilogx(f, np.degrees(np.unwrap(np.angle(g0))))
    axs[1].semilogx(f, np.degrees(np.unwrap(np.angle(g1))), "--")
    axs[1].set_ylabel("phase [deg]")
    axs[2].semilogx(f, bd.phase_deg - np.degrees(np.unwrap(np.angle(g0))), "C0o-", ms=3, label="baseline")
    axs[2].semilogx(f, bd.phase_deg - np.degrees(np.unwrap(np.angle(g1))), "C1s--", ms=3, label="improved")
    for m in rep["mismatch"]:
        if m["channel"] == "phase_deg":
            axs[2].axvspan(m["f_start_hz"], m["f_end_hz"], color="C3", alpha=0.15)
    axs[2].set_ylabel("phase residual [deg]")
    axs[2].set_xlabel("f [Hz]")
    axs[2].legend()
    path = os.path.join(out_dir, "bode.png")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path

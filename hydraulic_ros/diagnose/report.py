"""report.json, summary.md and PNG plots of a diagnosis (design: recordings-and-diagnosis.md)."""
from __future__ import annotations

import json
import os

import numpy as np


def _clean(o):
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (np.floating, float)):
        return float(o) if np.isfinite(o) else None
    if isinstance(o, np.integer):
        return int(o)
    return o


def summary_text(rep: dict) -> str:
    """Plain-words summary with the numbers."""
    v = rep["verdict"]
    dom = "frequency" if "f_start_hz" in rep.get("validation", {}) else "time"
    lines = ["# Model-discrepancy diagnosis", "", f"**Verdict: {v['effect']}** — {v['statement']}", ""]
    val = rep["validation"]
    if dom == "time":
        lines.append(f"Held-out validation: {val['t_start']:.2f}-{val['t_end']:.2f} s (fit on the data before it).")
    else:
        lines.append(f"Held-out validation: {len(val.get('f_hz', []))} frequencies (every other one), "
                     f"{val['f_start_hz']:g}-{val['f_end_hz']:g} Hz.")
    lines += ["", "| channel | baseline NRMSE | improved NRMSE |", "|---|---|---|"]
    for c, b in rep["baseline"]["fit"].items():
        i = rep["improved"]["fit"].get(c)
        lines.append(f"| {c} | {b:.4g} | {i:.4g} |" if i is not None else f"| {c} | {b:.4g} | - |")
    lines += ["", "## Mismatch windows"]
    if not rep["mismatch"]:
        lines.append("none beyond the noise")
    for m in rep["mismatch"][:10]:
        a, b = (m.get("t_start"), m.get("t_end")) if "t_start" in m else (m.get("f_start_hz"), m.get("f_end_hz"))
        lines.append(f"- {m['channel']}: {a:.3g}-{b:.3g} ({m['regime']}), share {m['share']:.0%}")
    fl = rep.get("replay_floor")
    if fl:
        lines += ["", "Replay error floor of the baseline (median window MSE over the noise variance): " +
                  ", ".join(f"{c} {d['median_window_mse_over_noise']:.2g}" for c, d in fl.items()) + "."]
    lines += ["", "## Candidates (best first)", "",
              "| effect | parameters | held-out score | BIC gain | one-step innovations: Ljung-Box p / max xcorr(u) |",
              "|---|---|---|---|---|"]
    for c in rep["candidates"]:
        ps = ", ".join(f"{k} = {x:.4g}" if isinstance(x, float) else f"{k} = {x}" for k, x in c["params"].items())
        wh = c.get("whiteness", {})
        ws = "; ".join(f"{ch} {d.get('ljung_box_p', float('nan')):.2g}/{d.get('max_xcorr_u', float('nan')):.2f}"
                       for ch, d in wh.items()) if wh else "-"
        lines.append(f"| {c['effect']} | {ps} | {c['score']:.1f} | {c.get('bic_gain', 0):.1f} | {ws} |")
    return "\n".join(lines) + "\n"


def write_report(out_dir: str, rep: dict, plot: dict | None = None, plotter=None) -> None:
    """Write report.json, summary.md and plots into ``out_dir`` (created)."""
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "report.json"), "w") as f:
        json.dump(_clean(rep), f, indent=2)
    with open(os.path.join(out_dir, "summary.md"), "w") as f:
        f.write(summary_text(rep))
    if plotter is not None:
        plotter(out_dir, rep, plot)


def plot_time(out_dir, rep, plot):
    """residuals.png (per channel, mismatch windows shaded) and heldout.png (measured / baseline / improved)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .engine import SKIP, WINDOW
    from .replay import CHANNELS
    dg = plot["dg"]
    t = dg.rec.t
    fig, axs = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    for i, c in enumerate(CHANNELS):
        ax = axs[i]
        for w, s in enumerate(plot["all_starts"]):
            ax.plot(t[s + SKIP:s + WINDOW], plot["r_all"][w, :, i], lw=0.6, color="C0")
        for m in rep["mismatch"]:
            if m["channel"] == c:
                ax.axvspan(m["t_start"], m["t_end"], color="C3", alpha=0.2)
        ax.set_ylabel(f"{c} residual")
    axs[-1].set_xlabel("t [s]")
    fig.suptitle("baseline replay residuals (mismatch windows shaded)")
    fig.savefig(os.path.join(out_dir, "residuals.png"), dpi=80)
    plt.close(fig)
    fig, axs = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    me = dg.me_val
    for i, c in enumerate(CHANNELS):
        ax = axs[i]
        for w, s in enumerate(dg.val_starts):
            tt = t[s:s + WINDOW]
            ax.plot(tt, me[w, :, i], color="k", lw=0.5, label="measured" if w == 0 else None)
            ax.plot(tt, plot["pr_base"][w, :, i], color="C0", lw=0.8, label="baseline" if w == 0 else None)
            ax.plot(tt, plot["pr_imp"][w, :, i], color="C2", lw=0.8, ls="--", label="improved" if w == 0 else None)
        ax.set_ylabel(c)
    axs[0].legend(loc="upper right")
    axs[-1].set_xlabel("t [s] (held-out)")
    fig.savefig(os.path.join(out_dir, "heldout.png"), dpi=80)
    plt.close(fig)

"""report.json, summary.md, the parameter file and PNG plots of a diagnosis (design:
recordings-and-diagnosis.md)."""
from __future__ import annotations

import json
import os

import numpy as np

CHANNELS = ("x_v", "p1", "p2", "force")


def _clean(o):
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (np.floating, float)):
        return float(o) if np.isfinite(o) else None
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.bool_):
        return bool(o)
    return o


def _fmt(x) -> str:
    return f"{x:.4g}" if isinstance(x, (float, int)) and not isinstance(x, bool) else str(x)


def summary_text(rep: dict) -> str:
    """Plain-words summary with the numbers."""
    v = rep["verdict"]
    lines = ["# Model-discrepancy diagnosis", "", f"**Verdict: {v['effect']}** — {v['statement']}", ""]
    val = rep["validation"]
    if "f_start_hz" in val:  # Bode diagnosis
        lines.append(f"Held-out validation: {len(val.get('f_hz', []))} frequencies (every other one), "
                     f"{val['f_start_hz']:g}-{val['f_end_hz']:g} Hz.")
        lines += ["", "| channel | baseline NRMSE | improved NRMSE |", "|---|---|---|"]
        for c, b in rep["baseline"]["fit"].items():
            i = rep["improved"]["fit"].get(c)
            lines.append(f"| {c} | {b:.4g} | {i:.4g} |" if i is not None else f"| {c} | {b:.4g} | - |")
        lines += ["", "## Mismatch"] + [f"- {m['channel']}: {m.get('f_start_hz', 0):.3g}-{m.get('f_end_hz', 0):.3g} Hz "
                                        f"({m['regime']})" for m in rep["mismatch"]]
        return "\n".join(lines) + "\n"
    fs = rep["fit_span"]
    lines.append(f"Fit span {fs['t_start']:.2f}-{fs['t_end']:.2f} s; held-out validation {val['t_start']:.2f}-"
                 f"{val['t_end']:.2f} s (no fit used it).")
    rec = rep.get("recording", {})
    smp = rec.get("sampling") or {}
    if smp:
        lines.append(f"Sampling: step {smp['dt_s'] * 1e3:.4g} ms, timestamp jitter rms {smp['jitter_rms_s'] * 1e6:.3g} us "
                     f"(max {smp['jitter_max_s'] * 1e6:.3g} us), {smp['lost_samples']} lost samples interpolated in "
                     f"{smp['interpolated_gaps']} gaps, {len(smp['long_gaps'])} long gaps"
                     + (f" (kept {smp['kept_piece'][0]:.3f}-{smp['kept_piece'][1]:.3f} s)" if smp["long_gaps"] else "")
                     + ".")
    for w in rec.get("warnings", []):
        lines.append(f"Warning: {w}")
    hum = rep.get("sensor_artefacts", {}).get("mains_hum", {})
    lines += ["", "## Sensor artefacts", ""]
    if hum:
        lines += [f"- mains hum on {c}: {h['amplitude_pa']:.0f} Pa at {h['frequency_hz']:.3f} Hz (removed before the "
                  "diagnosis; a sensor artefact, not plant physics)" for c, h in hum.items()]
    else:
        lines.append("- no mains hum found")
    lines += ["", "## Calibration (re-fitted on the fit span before looking for missing physics)", "",
              "| parameter | nominal | fitted | 95 % interval |", "|---|---|---|---|"]
    for k, d in rep.get("calibration", {}).items():
        lo, hi = d["ci95"]
        lines.append(f"| {k} | {d['nominal']:.4g} | {d['fitted']:.4g} | {_fmt(lo)} .. {_fmt(hi)} |")
    lines += ["", "## Held-out fit (validation span)", "",
              "| channel | baseline NRMSE | improved NRMSE | baseline block ratio | after |", "|---|---|---|---|---|"]
    bs = rep["baseline"].get("structure", rep["baseline"]["heldout"])
    im = rep["improved"]["heldout"]
    for c in CHANNELS:
        b, i = rep["baseline"]["fit"].get(c), rep["improved"]["fit"].get(c)
        lines.append(f"| {c} | {_fmt(b)} | {_fmt(i)} | {bs[c]['block_ratio']:.3g} | {im[c]['block_ratio']:.3g} |")
    lines += ["", "Block ratio: mean square of 50 ms residual block means over what white noise at the channel's "
              "noise level gives (1 = white at the noise level)."]
    lines += ["", "## Mismatch windows (baseline)"]
    if not rep["mismatch"]:
        lines.append("none beyond the noise")
    for m in rep["mismatch"][:10]:
        lines.append(f"- {m['channel']}: {m['t_start']:.3g}-{m['t_end']:.3g} s ({m['regime']}), block ratio "
                     f"{m['excess_over_noise']:.3g}, share {m['share']:.0%}")
    sup = rep.get("supply")
    if sup:
        lines += ["", "## Recorded supply pressure p_s (the direct test of the supply effects)", "",
                  f"Level {sup['level']['fitted']:.6g} Pa (model {sup['level']['nominal']:.6g} Pa), noise "
                  f"{sup['noise_pa']:.3g} Pa, held-out block ratio {sup['baseline_block_ratio']:.3g}.", ""]
        for c in sup["candidates"]:
            ps = ", ".join(f"{k} = {_fmt(x)}" for k, x in c["params"].items())
            lines.append(f"- {c['effect']}: {ps}; held-out gain {c['heldout_chi2_gain']:.0f}: "
                         + ("explains p_s" if c["explains"] else c["why_not"]))
    lims = rep.get("detection_limits") or {}
    if lims:
        lines += ["", "## What this recording cannot rule out", ""]
        lines += [f"- {name}: {d['statement']}" for name, d in lims.items()]
    lines += ["", "## Candidates (best held-out gain first; every effect tried)", "",
              "| effect | parameters | held-out chi-square gain | block ratios after (x_v, p1, p2, force) | explains |",
              "|---|---|---|---|---|"]
    for c in rep["candidates"]:
        ps = ", ".join(f"{k} = {_fmt(x)}" for k, x in c["params"].items())
        st = c.get("structure", c["heldout"])
        br = " / ".join(f"{st[ch]['block_ratio']:.3g}" for ch in CHANNELS)
        ex = "yes" if c.get("explains") else (c.get("why_not") or "no")
        lines.append(f"| {c['effect']} | {ps} | {c['heldout_chi2_gain']:.0f} | {br} | {ex} |")
    if rep.get("parameters"):
        lines += ["", "`--write-params` writes the recalibrated parameters"
                  + (f" and the {v['effect']} parameters" if v["effect"] not in ("none", "unexplained", "ambiguous") else "")
                  + " (PlantParameters names, ROS parameter-file layout)."]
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


def parameter_file_contents(rep: dict, source: str = "") -> tuple[dict, dict, str]:
    """(values, comments, header) of the parameter file a diagnosis writes: every PlantParameters
    value (recalibrated, plus a named effect's extension parameters), then the sensor artefacts
    found (pressure sensor offset/gain, position sensor lag, mains hum) under their own names."""
    pars = rep["parameters"]
    values = dict(pars["plant"])
    comments = {}
    for k, d in rep.get("calibration", {}).items():
        lo, hi = d["ci95"]
        comments[k] = f"recalibrated (nominal {d['nominal']:.6g}, 95 % {_fmt(lo)} .. {_fmt(hi)})"
    for k, v in pars.get("recalibrated_with_effect", {}).items():
        comments[k] = f"recalibrated with the named effect (nominal {rep['calibration'][k]['nominal']:.6g})"
    v = rep["verdict"]
    for k in pars.get("effect_parameters", []):
        comments[k] = f"effect {v['effect']} (named by the diagnosis)"
    for k, x in pars.get("sensor", {}).items():
        values[k] = x
        comments[k] = "sensor artefact (not a plant parameter): correct the measurement with it"
    header = (f"Parameters from hydraulic-diagnose {source}\nverdict: {v['effect']}: {v['statement'][:300]}\n"
              "Load after the base configuration: --params-file config/hydraulic_ros.yaml --params-file THIS")
    return values, comments, header


def write_parameters(path: str, rep: dict, source: str = "") -> None:
    """The diagnosis' parameter file (ROS parameter-file layout, floats YAML reads as floats)."""
    from ..model.parameters import write_parameter_file

    values, comments, header = parameter_file_contents(rep, source)
    write_parameter_file(path, values, comments=comments, header=header)


def plot_time(out_dir, rep, plot):
    """residuals.png: validation-span residual of each balance, baseline and verdict model, with
    50 ms block means; heldout.png: measured against predicted (baseline, verdict model)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    dg, base, imp = plot["dg"], plot["base"], plot["improved"]
    m = dg.model
    sp = m.spans["val"]
    t = m.rec.t
    units = {"x_v": "V", "p1": "Pa", "p2": "Pa", "force": "N"}
    fig, axs = plt.subplots(4, 1, figsize=(11, 10), sharex=True)
    for ax, c in zip(axs, CHANNELS):
        for lab, res, col in (("baseline (recalibrated)", base["res"][c], "C0"), ("verdict model", imp["res"][c], "C2")):
            r = np.asarray(res)
            if r.ndim == 2:
                tt = t[m._window_index(sp.windows)]
            else:
                tt = t[sp.start:sp.stop]
            ax.plot(tt.ravel(), r.ravel(), ",", color=col, alpha=0.4)
            rb = np.convolve(np.nan_to_num(r.ravel()), np.ones(50) / 50, mode="same")
            ax.plot(tt.ravel(), rb, lw=1.0, color=col, label=lab)
        for mm in rep["mismatch"]:
            if mm["channel"] == c:
                ax.axvspan(mm["t_start"], mm["t_end"], color="C3", alpha=0.15)
        ax.set_ylabel(f"{c} residual [{units[c]}]")
    axs[0].legend(loc="upper right")
    axs[-1].set_xlabel("t [s] (validation span)")
    fig.suptitle(f"balance residuals; verdict {rep['verdict']['effect']}")
    fig.savefig(os.path.join(out_dir, "residuals.png"), dpi=80)
    plt.close(fig)
    fig, axs = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    sl = slice(sp.start, sp.stop)
    axs[0].plot(t[sl], m.x_v[sl], color="k", lw=0.5, label="measured")
    axs[0].plot(t[sl], m.x_v[sl] - base["res"]["x_v"], color="C0", lw=0.8, label="valve model")
    axs[0].set_ylabel("x_v [V]")
    tt = t[m._window_index(sp.windows)]
    for ax, c in zip(axs[1:], ("p1", "p2")):
        meas = m.p[c][m._window_index(sp.windows)]
        for w in range(tt.shape[0]):
            ax.plot(tt[w], meas[w], color="k", lw=0.4, label="measured" if w == 0 else None)
            ax.plot(tt[w], meas[w] - base["res"][c][w], color="C0", lw=0.8, label="baseline" if w == 0 else None)
            ax.plot(tt[w], meas[w] - imp["res"][c][w], color="C2", lw=0.8, ls="--", label="verdict" if w == 0 else None)
        ax.set_ylabel(f"{c} [Pa]")
    axs[0].legend(loc="upper right")
    axs[1].legend(loc="upper right")
    axs[-1].set_xlabel("t [s] (held-out)")
    fig.savefig(os.path.join(out_dir, "heldout.png"), dpi=80)
    plt.close(fig)

"""``report.json``, ``summary.md`` and the figures of a diagnosis (the report's layout: the design
page, docs/design/diagnosis.md)."""
from __future__ import annotations

import os

from ..jsonio import write_json
from .channels import CHANNEL_UNITS, CHANNELS

def _fmt(x) -> str:
    return f"{x:.4g}" if isinstance(x, (float, int)) and not isinstance(x, bool) else str(x)


def summary_text(rep: dict) -> str:
    """Plain-words summary with the numbers."""
    v = rep["verdict"]
    lines = ["# Model-discrepancy diagnosis", "", f"**Verdict: {v['effect']}** — {v['statement']}", ""]
    if len(v.get("effects") or []) > 1:
        lines += ["Effects named (the leading one first):", ""] + [
            f"- **{e['effect']}**: {e['statement']}" for e in v["effects"]] + [""]
    for pr in v.get("proposal") or []:
        lines += [f"**Hypothesis (not a verdict):** in the {pr['balance']} balance, {pr['words']}: coefficient "
                  f"{pr['coefficient']:.4g} {pr['unit']} (95 % {_fmt(pr['ci95'][0])} .. {_fmt(pr['ci95'][1])}), held-out "
                  f"chi-square gain {pr['heldout_chi2_gain']:.0f}; held-out NRMSE "
                  + ", ".join(f"{c} {_fmt(pr['fit_before'][c])} -> {_fmt(pr['fit_after'][c])}" for c in pr["fit_before"])
                  + ("; fitted with " + ", ".join(f"{k} {_fmt(v)}" for k, v in pr["fitted_with"].items())
                     if pr.get("fitted_with") else "")
                  + ". A term outside the catalogue; --write-params does not write it.", ""]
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
    arte = rep.get("sensor_artefacts", {})
    hum = arte.get("mains_hum", {})
    lines += ["", "## Sensor artefacts (never plant physics)", ""]
    if hum:
        lines += [f"- mains hum on {c}: {h['amplitude_pa']:.0f} Pa at {h['frequency_hz']:.3f} Hz (removed before the "
                  "diagnosis)" for c, h in hum.items()]
    else:
        lines.append("- no mains hum found")
    for c, sp in (arte.get("spikes") or {}).items():
        ts = ", ".join(f"{t:.3f}" for t in sp["t_s"][:8]) + (" ..." if sp["count"] > 8 else "")
        lines.append(f"- {sp['count']} spike(s) on {c} at {ts} s (replaced, left out of every fit and statistic)")
    if arte.get("noise"):
        lines.append("- noise estimated from the fit span's residual: " + "; ".join(
            f"{c} {n['level']:.3g} {CHANNEL_UNITS[c]}, lag-1 correlation {n['lag1_correlation']:.2f}"
            for c, n in arte["noise"].items()) + " (every statistic is judged against this noise)")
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
    sel = rep.get("selection")
    if sel:
        lines += ["", "## Several effects at once (forward selection)", ""] + [f"- {st}" for st in sel["steps"]]
    if rep.get("parameters"):
        named = [e["effect"] for e in v.get("effects") or []]
        lines += ["", "`--write-params` writes the recalibrated parameters"
                  + (f" and the parameters of {' and '.join(named)}" if named else "")
                  + " (PlantParameters names, ROS parameter-file layout); never a proposal's term."]
    return "\n".join(lines) + "\n"


def write_report(out_dir: str, result, plots: bool = True) -> list:
    """Write ``report.json``, ``summary.md`` and (``plots``) the figures of a diagnosis into ``out_dir``.

    Parameters
    ----------
    out_dir : str
        Output folder (created).
    result : Diagnosis or BodeDiagnosis
        The typed result (``to_json()``, ``plot(out_dir)``).
    plots : bool
        Also write the PNG figures.

    Returns
    -------
    list of str
        The files written.
    """
    os.makedirs(out_dir, exist_ok=True)
    rep = result.to_json()
    files = [os.path.join(out_dir, "report.json"), os.path.join(out_dir, "summary.md")]
    write_json(files[0], rep)
    with open(files[1], "w", encoding="utf-8") as f:
        f.write(summary_text(rep))
    if plots:
        files += result.plot(out_dir)
    return files

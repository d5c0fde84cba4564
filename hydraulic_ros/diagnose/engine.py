"""Time-domain diagnosis: recalibrate, then look for missing physics, judged on held-out data.

:func:`diagnose` is orchestration only:

1. The recording is cut into a fit span (the first ``fit_fraction``) and a validation span.
   Mains hum is found in the pressure channels' hydraulic residual and removed (a sensor
   artefact, reported under ``sensor_artefacts``).
2. **Recalibration** (:meth:`.evaluation.Evaluator.calibrate`): the parameters a user most often
   has wrong are re-fitted on the fit span. The recalibrated model is the baseline; each channel's
   noise is estimated from its residual (:mod:`.noise`).
3. **Candidates**: every catalogue effect (each of its forms, :mod:`.effects`) is fitted on the fit
   span together with the calibration parameters of the balances it shows in.
4. **Held-out judgement** (:mod:`.verdict`): residual statistics of the baseline and of every
   candidate on the validation span decide between ``none``, one effect, ``ambiguous`` and
   ``unexplained``.
5. A recorded ``p_s`` tests the supply effects directly (:mod:`.supply`).

The balances are the subsystem residuals of :mod:`.balances` (valve, hydraulics driven by the
measured motion, force balance), not a replay of the whole plant: the whole plant's breakaway
instants are chaotic (module docstring there), the subsystems' residuals are noise at the
sensors' level when the model is right.
"""
from __future__ import annotations

import time

import numpy as np

from . import effects as effects_pkg
from .balances import BURST_ACCEL, BURST_ACCEL_SHORT, BURST_PAD
from .channels import CHANNELS, SUBSYSTEMS
from .evaluation import MIN_DURATION, Evaluator  # noqa: F401 - MIN_DURATION re-exported for the CLI
from .mismatch import mismatch_windows
from .model import WINDOW
from .parameter_file import written_parameters
from .result import Candidate, Diagnosis
from .sensors import SensorArtefacts
from .statistics import BLOCK
from .supply import analyse_supply, supply_verdict
from .verdict import judge

FIRST_CALIBRATION_ITERATIONS = 3  # Levenberg-Marquardt Jacobians of the first calibration (only the hum search uses it)
STRUCTURE_CANDIDATES = 5  # candidates (best held-out gains) whose structure is judged
POLISHED = 3  # best candidates refitted jointly with their calibration parameters, longer
PUBLIC_STATS = ("rms_over_noise", "block_ratio", "xcorr_u", "n", "chi2")


def public_stats(st: dict) -> dict:
    """The per-channel statistics a report shows."""
    return {k: v for k, v in st.items() if k in PUBLIC_STATS}


def _candidate(eff, var) -> Candidate:
    return Candidate(effect=eff.name, kind=eff.kind, form=var.label, subsystems=list(eff.subsystems),
                     signature=eff.signature, separating_test=eff.separating_test, lookalikes=list(eff.lookalikes),
                     definition=eff, variant=var)


def _fill(ev: Evaluator, c: Candidate, r, ho: dict, base: dict) -> None:
    """A candidate's fields from a fit ``r`` and its held-out evaluation ``ho``."""
    names = {p.name for p in c.variant.params}
    c.params = dict(c.variant.report) | {p.name: float(v) for p, v in r.values.items() if p.name in names}
    c.ci95 = {p.name: [float(a), float(b)] for p, (a, b) in r.ci95.items() if p.name in names}
    c.recalibrated = {p.name: float(v) for p, v in r.values.items() if p.name not in names}
    c.heldout_chi2_gain = float(base["chi2"] - ho["chi2"])
    c.effect_size = ev.effect_size(ho, base, periodic=c.definition.periodic)
    c.heldout = {ch: public_stats(ho["stats"][ch]) for ch in CHANNELS}
    c.fit = ev.nrmse(ho["res"], r.params)
    c.evaluations = r.nfev
    c.heldout_eval, c.fit_result = ho, r


def _say_candidate(say, c: Candidate, ho: dict) -> None:
    vals = {k: v for k, v in c.params.items() if not isinstance(v, str)}
    say(f"diagnose: {c.effect:30s} {c.form:12s} " + ", ".join(f"{k} = {v:.4g}" for k, v in vals.items())
        + f"  held-out gain {c.heldout_chi2_gain:.0f}, block ratios "
        + " ".join(f"{ho['stats'][ch]['block_ratio']:.2f}" for ch in CHANNELS))


def diagnose(rec, params, effect_names=None, fit_fraction: float = 0.6, log=None) -> Diagnosis:
    """Full diagnosis of a recording.

    Parameters
    ----------
    rec : Recording
        The recording (uniform sampling; :func:`hydraulic_ros.recording.read_recording` with
        ``regularise=True`` repairs short gaps).
    params : PlantParameters
        The user's model.
    effect_names : iterable of str, optional
        The catalogue subset to try (default: every shipped effect).
    fit_fraction : float
        Share of the recording, from its start, used for fitting; the rest is held out.
    log : callable, optional
        Progress sink (default: stderr).

    Returns
    -------
    Diagnosis
        The typed result; ``to_json()`` is ``report.json``.

    Raises
    ------
    ValueError
        When the recording is too short (:data:`MIN_DURATION`).
    """
    t0 = time.perf_counter()
    ev = Evaluator(rec, params, fit_fraction, log=log)
    say = ev.log
    m = ev.model
    # 1. mains hum, found against the nominal model, then against the recalibrated one
    m.remove_mains_hum(params)
    cal_params = ev.calibrate(iterations=FIRST_CALIBRATION_ITERATIONS)
    hum = m.remove_mains_hum(cal_params)
    # noise levels from the recalibrated model's residual, then the final calibration
    m.set_noise_from(m.residuals(cal_params, SensorArtefacts(), "all"))
    cal_params = ev.calibrate(cal_params)
    nz = ev.noise
    say(f"diagnose: {rec.duration:.1f} s recording, noise x_v {nz['x_v'].level:.2g} V, p1 {nz['p1'].level:.3g} Pa, "
        f"p2 {nz['p2'].level:.3g} Pa, force {nz['force'].level:.3g} N; mains hum "
        + (", ".join(f"{c} {h['amplitude_pa']:.0f} Pa at {h['frequency_hz']:.2f} Hz" for c, h in hum.items()) or "none"))
    calibration = ev.calibration_report()
    say("diagnose: recalibrated " + ", ".join(f"{k} {d['nominal']:.4g} -> {d['fitted']:.4g}"
                                              for k, d in calibration.items()))
    base = ev.heldout(*ev.cal)
    base_nom = ev.heldout(params, SensorArtefacts())
    say("diagnose: held-out block ratio (1 = the noise alone) " +
        ", ".join(f"{c} {base['stats'][c]['block_ratio']:.2f}" for c in CHANNELS))
    # 2. candidates
    cands, limits = [], {}
    for eff in effects_pkg.load(effect_names):
        if eff.limit is not None:
            limits[eff.name] = eff.limit(ev)
        for var in eff.variants:
            r = ev.fit_candidate(eff, var)
            ho = ev.heldout(r.params, r.art, eff.subsystems, base)
            c = _candidate(eff, var)
            _fill(ev, c, r, ho, base)
            cands.append(c)
            _say_candidate(say, c, ho)
    # 3. the best candidates (by held-out gain) refitted jointly with their calibration
    for c in sorted(cands, key=lambda c: -c.heldout_chi2_gain)[:POLISHED]:
        r = ev.fit_candidate(c.definition, c.variant, polish=True, start=c.fit_result)
        ho = ev.heldout(r.params, r.art, c.definition.subsystems, base)
        if ho["chi2"] < c.heldout_eval["chi2"]:
            _fill(ev, c, r, ho, base)
        say(f"diagnose: polished {c.effect} {c.form}: held-out gain {c.heldout_chi2_gain:.0f}")
    # 4. structure left on the validation span once only the calibration is re-fitted there
    base_struct = ev.structure(*ev.cal, SUBSYSTEMS)
    base["structure"] = base_struct["stats"]
    for c in sorted(cands, key=lambda c: -c.heldout_chi2_gain)[:STRUCTURE_CANDIDATES]:
        if c.heldout_chi2_gain <= 0:
            continue
        st = ev.structure(c.fit_result.params, c.fit_result.art, c.definition.subsystems, base_struct)
        c.structure = {ch: public_stats(st["stats"][ch]) for ch in CHANNELS}
        c.recalibrated_chi2_gain = float(base_struct["chi2"] - st["chi2"])
    say("diagnose: structure with the calibration re-fitted on the validation span, baseline: " +
        ", ".join(f"{ch} {base['structure'][ch]['block_ratio']:.2f}" for ch in CHANNELS))
    where = mismatch_windows(m, base, ev.noise, params["stroke"])
    verdict, chosen = judge(base, cands, where)
    # 5. a recorded supply pressure tests the supply effects directly (diagnose/supply.py)
    hum_f = next((h["frequency_hz"] for h in hum.values()), None)
    supply = analyse_supply(rec, ev.cal[0], m.n_fit, hum_f)
    if supply is not None:
        named = supply["named"]
        say("diagnose: recorded p_s: level {:.4g} Pa (nominal {:.4g}), ".format(supply["level"]["fitted"],
                                                                            supply["level"]["nominal"])
            + "; ".join(f"{c['effect']} held-out gain {c['heldout_chi2_gain']:.0f}" for c in supply["candidates"]))
        if named and verdict.effect in ("none", "unexplained", "ambiguous", named["effect"]):
            verdict, chosen = supply_verdict(supply), None
        elif named:  # two effects at once: the balances' verdict stands, the measured one is said
            verdict.statement += "; also measured on the recorded p_s: " + supply_verdict(supply).statement
    best_per_effect = {}
    for c in sorted(cands, key=lambda c: -c.heldout_chi2_gain):
        best_per_effect.setdefault(c.effect, c)
    imp = chosen.heldout_eval if chosen else base
    result = Diagnosis(
        recording={"source": rec.source, "duration_s": rec.duration, "dt_s": rec.dt,
                   "closed_loop": rec.x_ref is not None, "sampling": dict(getattr(rec, "sampling", {}) or {}),
                   "warnings": list(getattr(rec, "warnings", []) or [])},
        noise={c: float(n.level) for c, n in ev.noise.items()},
        sensor_artefacts={"mains_hum": hum},
        validation={"t_start": float(rec.t[m.spans["val"].start]), "t_end": float(rec.t[m.n - 1])},
        fit_span={"t_start": float(rec.t[0]), "t_end": float(rec.t[m.spans["fit"].stop - 1])},
        method={"balances": "valve from command; hydraulics from measured motion, windows of "
                            f"{WINDOW * m.dt:g} s with estimated initial pressures; force balance outside "
                            "stick-slip bursts with the bristle state re-estimated after each burst",
                "block_samples": BLOCK, "burst_accel_m_s2": [BURST_ACCEL, BURST_ACCEL_SHORT],
                "burst_pad_samples": BURST_PAD, "force_share_used": float(np.mean(~m.bad)),
                "replay_evaluations": int(ev.evaluations)},
        calibration=calibration,
        baseline={"fit": ev.nrmse(base["res"], ev.cal[0]),
                  "heldout": {c: public_stats(base["stats"][c]) for c in CHANNELS},
                  "nominal_heldout": {c: public_stats(base_nom["stats"][c]) for c in CHANNELS},
                  "structure": {c: public_stats(base["structure"][c]) for c in CHANNELS}},
        mismatch=where,
        candidates=sorted(best_per_effect.values(), key=lambda c: -c.heldout_chi2_gain),
        forms_tried=[{"effect": c.effect, "form": c.form, "params": c.params,
                      "heldout_chi2_gain": c.heldout_chi2_gain} for c in cands],
        verdict=verdict,
        detection_limits=limits,
        supply=supply,
        improved={"fit": ev.nrmse(imp["res"], ev.cal[0]), "effect": verdict.effect,
                  "heldout": {c: public_stats(imp["stats"][c]) for c in CHANNELS}},
        parameters=written_parameters(ev, chosen, supply),
        wall_s=time.perf_counter() - t0,
        evaluator=ev, base_eval=base, improved_eval=imp)
    say(f"diagnose: verdict {verdict.effect}: {verdict.statement}")
    return result

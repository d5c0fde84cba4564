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
from threadpoolctl import threadpool_limits

from . import effects as effects_pkg
from .balances import BURST_ACCEL, BURST_ACCEL_SHORT, BURST_PAD
from .channels import CHANNELS, SUBSYSTEMS
from .evaluation import MIN_DURATION, Evaluator  # noqa: F401 - MIN_DURATION re-exported for the CLI
from .candidates import SecondFold, cross_validate, fit_round, judge_structure, public_stats
from .mismatch import mismatch_windows
from .model import WINDOW
from .parameter_file import written_parameters
from .result import Diagnosis
from .sensors import SensorArtefacts
from .statistics import BLOCK
from .supply import analyse_supply, supply_verdict
from .proposal import propose
from .selection import forward_selection
from .verdict import judge, judge_model, proposal_verdict

FIRST_CALIBRATION_ITERATIONS = 3  # Levenberg-Marquardt Jacobians of the first calibration (only the hum search uses it)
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
    # BLAS single-threaded while it runs: the diagnosis' least squares are tall and thin (tens of thousands
    # of residuals, 1-6 columns), and OpenBLAS' threads on them cost more than they share (measured on 2
    # cores: a 30 s recording in 8.19 s with two BLAS threads, 5.00 s with one)
    with threadpool_limits(limits=1, user_api="blas"):
        return _diagnose(rec, params, effect_names, fit_fraction, log)


def _diagnose(rec, params, effect_names, fit_fraction, log) -> Diagnosis:
    """:func:`diagnose`'s work (BLAS limits set by the caller)."""
    t0 = time.perf_counter()
    ev = Evaluator(rec, params, fit_fraction, log=log)
    say = ev.log
    m = ev.model
    # 1. mains hum, found against the nominal model, then against the recalibrated one
    m.remove_mains_hum(params)
    cal_params = ev.calibrate(iterations=FIRST_CALIBRATION_ITERATIONS)
    hum = m.remove_mains_hum(cal_params)
    # each channel's noise (level and correlation) from the fit span's residual of the recalibrated
    # model, then the final calibration (weighted by it) and the noise once more from its residual
    ev.estimate_noise()
    cal_params = ev.calibrate(cal_params)
    nz = ev.estimate_noise()
    say(f"diagnose: {rec.duration:.1f} s recording, noise " + ", ".join(
        f"{c} {n.level:.3g} (lag-1 correlation {n.lag1_correlation:.2f})" for c, n in nz.items()) + "; mains hum "
        + (", ".join(f"{c} {h['amplitude_pa']:.0f} Pa at {h['frequency_hz']:.2f} Hz" for c, h in hum.items()) or "none")
        + "; spikes " + (", ".join(f"{c} {len(i)}" for c, i in ev.spikes.items()) or "none"))
    calibration = ev.calibration_report()
    say("diagnose: recalibrated " + ", ".join(f"{k} {d['nominal']:.4g} -> {d['fitted']:.4g}"
                                              for k, d in calibration.items()))
    base = ev.heldout(*ev.cal)
    base_nom = ev.heldout(params, SensorArtefacts())
    say("diagnose: held-out block ratio (1 = the noise alone) " +
        ", ".join(f"{c} {base['stats'][c]['block_ratio']:.2f}" for c in CHANNELS))
    # 2. every catalogue effect's forms fitted on the fit span, judged on the validation span; the best
    # polished jointly with their calibration
    effects = effects_pkg.load(effect_names)
    limits = {eff.name: eff.limit(ev) for eff in effects if eff.limit is not None}
    cands = fit_round(ev, effects, base, log=say)
    fold2 = SecondFold(ev)  # every candidate judged on both folds (held-out gain summed)
    cross_validate(fold2, cands)
    # 3. structure left on the validation span once only the calibration is re-fitted there
    base_struct = ev.structure(*ev.cal, SUBSYSTEMS)
    base["structure"] = base_struct["stats"]
    judge_structure(ev, cands, base_struct)
    say("diagnose: structure with the calibration re-fitted on the validation span, baseline: " +
        ", ".join(f"{ch} {base['structure'][ch]['block_ratio']:.2f}" for ch in CHANNELS))
    where = mismatch_windows(m, base, ev.noise, params["stroke"])
    verdict, chosen = judge(base, cands, where)
    selection = None
    if verdict.effect == "unexplained":  # several effects at once (selection.py)
        selection = forward_selection(ev, effects, base, base_struct, cands, fold2, log=say)
        verdict, chosen = judge_model(base, selection, verdict, ev.base_mass)
    if verdict.effect in ("unexplained", "none"):  # a term outside the catalogue, as a hypothesis (proposal.py)
        partial = selection["model"] if selection and selection["model"] is not None else None
        on = (partial.fit_result.params, partial.fit_result.art, partial.heldout_eval) if partial else (*ev.cal, base)
        proposal = propose(ev, *on, log=say)
        if verdict.effect == "unexplained":
            verdict.proposal = proposal
        elif proposal:  # behind none: a significant library term is evidence of a mismatch
            verdict = proposal_verdict(verdict, proposal)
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
        sensor_artefacts={"mains_hum": hum, **ev.sensor_artefacts()},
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
        selection=None if selection is None else {
            "steps": selection["steps"], "gain_on_top_of_the_others": dict(selection["members"]),
            "tried_on_top": [{"on": [e.name for e, _ in c.components[:-1]], "effect": c.effect, "form": c.form,
                              "params": c.params, "heldout_chi2_gain": c.heldout_chi2_gain} for c in selection["tried"]]},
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

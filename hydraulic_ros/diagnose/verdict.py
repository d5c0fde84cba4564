"""The verdict: what the held-out evidence allows to be said, and nothing more.

Evidence per candidate (:class:`~.result.Candidate`; all on the validation span, which no fit used):

- ``heldout_chi2_gain``: how much the candidate, fitted on the fit span with the calibration of
  its balances, lowers the whitened chi-square sum of the balance residuals (valve, both chambers,
  force) below the recalibrated baseline; the residuals are whitened by each channel's noise model
  estimated from the recording (:mod:`.noise`);
- per channel the **block ratio**: mean square of 50-sample block means over what the channel's
  noise gives (1 = noise only; any slow structure raises it), judged with the calibration
  parameters (only they) re-fitted on the validation span, so that a calibration extrapolated
  beyond the fit span's speeds or pressures is not taken for physics;
- per channel the largest correlation of the residual's block means with the command's;
- ``effect_size``: how far the candidate moves the held-out prediction, in block-noise levels.

Decision (thresholds: :mod:`.thresholds`):

1. **none**: no candidate explains anything (below) and there is no evidence of a mismatch: no
   baseline channel keeps structure once recalibrated (block ratio below ``MISMATCH_RATIO``) and
   no significant candidate gains beyond what that recalibration does. The report shows the
   calibration.
2. A candidate **explains** the mismatch when its gain is significant (``SIGNIFICANT_GAIN``, summed
   over the two folds of the held-out evaluation, each fold's gain positive; an effect that names the
   channels of its own signature, ``Effect.evidence_channels``, must gain there by itself), it moves the held-out prediction by at least ``MIN_EFFECT_SIZE`` block-noise levels (a 0.02 %
   sensor gain can be "significant" and still mean nothing), its main parameter is
   distinguishable from the neutral value (95 % interval), and what it leaves is noise at the
   sensors' level, uncorrelated with the command: every channel's block ratio at most
   ``EXPLAINED_RATIO``, the command correlation of the balances it touches below ``MAX_INPUT_XCORR``
   where their block means carry more than the noise (block ratio above 1).
3. One explaining candidate, clearly ahead of every other that explains (by more than ``TIE`` of
   its gain, or the other is the more elaborate model and no better): it is **named**, unless a
   candidate of another effect that is evidence (:func:`is_evidence`) but does not explain gains more
   than it by more than ``TIE``: then the recording holds more than the explaining effect carries
   (a small pressure-sensor gain that whitens weak balances beside a stronger friction drift and a
   leak), and the verdict is left to the forward selection (``unexplained`` here). Look-alikes
   are compared against each other here, not only against the baseline: an offset against a gain,
   a spring against drift and a payload, a leak against a null bias all compete in the same
   ranking, and the one that leaves structure is not an explanation. Within one effect a more
   elaborate form (a second-order lag, a localised bump) is named only when it beats the simpler
   one by more than ``TIE``; otherwise the statement says the forms are not separated.
4. Two or more explaining candidates within ``TIE``: **ambiguous between** them, with the
   experiment that separates them. Sensor artefacts first in the statement.
5. Evidence of a mismatch that no candidate explains: **unexplained**, saying where (channel, time
   window, regime) and which candidate came closest and why it does not explain it.
"""
from __future__ import annotations

import numpy as np

from .channels import CHANNEL_WORDS, channels_of
from .result import NamedEffect, Verdict
from .thresholds import EXPLAINED_RATIO, MAX_INPUT_XCORR, MISMATCH_RATIO, MIN_EFFECT_SIZE, SIGNIFICANT_GAIN, TIE


def has_own_signature(c) -> tuple[bool, str]:
    """Whether candidate ``c`` gains in the channels that carry its effect's own signature
    (``Effect.evidence_channels``; an effect without them always does): half of ``SIGNIFICANT_GAIN``
    on the first fold, summed over those channels. Returns (bool, the reason when not)."""
    own = getattr(c.definition, "evidence_channels", ())
    if own and c.channel_gains:
        g = sum(c.channel_gains.get(ch, 0.0) for ch in own)
        if g < 0.5 * SIGNIFICANT_GAIN:
            return False, (f"its own signature is not in the recording: held-out gain {g:.0f} in "
                           f"{' and '.join(own)} (the gain is elsewhere)")
    return True, ""


def is_evidence(c) -> tuple[bool, str]:
    """Whether candidate ``c`` is evidence of an effect, whatever structure it leaves: a significant
    held-out gain (summed over both folds), a positive gain in each fold (the same physics in both
    halves of the recording), an effect of at least one block-noise level, and a main parameter whose
    95 % interval excludes its neutral value. Returns (bool, the reason when not)."""
    if c.heldout_chi2_gain < SIGNIFICANT_GAIN:
        return False, f"held-out gain {c.heldout_chi2_gain:.0f} is not significant"
    if c.fold_gains and min(c.fold_gains) <= 0.0:
        return False, (f"the two halves disagree (held-out gain {c.fold_gains[0]:.0f} on the validation span, "
                       f"{c.fold_gains[1]:.0f} on the fit span): not the same physics in both")
    ok, why = has_own_signature(c)
    if not ok:
        return ok, why
    if c.effect_size < MIN_EFFECT_SIZE:
        return False, (f"it changes the held-out prediction by {c.effect_size:.2f} block-noise levels only "
                       "(too small to matter)")
    main = c.main_parameter
    ci = c.ci95.get(main.name)
    if ci and ci[0] <= main.neutral <= ci[1]:
        return False, f"its {main.name} is not distinguishable from {main.neutral:g} (95 % {ci[0]:.3g} .. {ci[1]:.3g})"
    return True, ""


def explains(c) -> tuple[bool, str]:
    """Whether candidate ``c`` explains the mismatch (:func:`is_evidence`, and what it leaves is noise at
    the sensors' level, uncorrelated with the command), with the reason when it does not.

    Parameters
    ----------
    c : Candidate
        A fitted, held-out-evaluated candidate.

    Returns
    -------
    (bool, str)
        True and ``""``, or False and one line saying which test it failed.
    """
    ok, why = is_evidence(c)
    if not ok:
        return ok, why
    why = leftover_structure(c)
    return not why, why


def leftover_structure(c) -> str:
    """What candidate (or joint model) ``c`` leaves that is not noise, in one line, or ``""``: a
    channel's block ratio above ``EXPLAINED_RATIO``, or, in the balances it touches, a residual
    correlated with the command (the structure tests of :func:`explains`)."""
    touched = set(channels_of(c.subsystems))
    for ch, st in c.judged_stats.items():
        r = st["block_ratio"]
        if np.isfinite(r) and r > EXPLAINED_RATIO:
            return f"leaves structure in {ch} (block ratio {r:.2f})"
        xc = st.get("xcorr_u", 0.0)
        # the correlation is scale-free: it judges a leftover only where the block means carry more
        # than the noise (block ratio above 1); below, a command-shaped remainder is smaller than the
        # noise's own block scatter (an 8000 N/m spring's baseline misfit raises the force noise
        # estimate: what the spring leaves has block ratio 0.16 and correlation 0.52)
        if ch in touched and r > 1.0 and xc > MAX_INPUT_XCORR:
            return f"leaves a residual in {ch} correlated with the command ({xc:.2f})"
    return ""


def ties_with(c, top) -> bool:
    """Whether ``c`` fits within the tie margin of ``top`` (its held-out gain at least ``1 - TIE`` of
    ``top``'s) and is no more elaborate (parsimony: a rival with more parameters that is no better
    does not tie)."""
    return (c.heldout_chi2_gain >= (1.0 - TIE) * top.heldout_chi2_gain
            and len(c.variant.params) <= len(top.variant.params))


def statement_params(c) -> str:
    """A candidate's parameters in words, with their 95 % intervals."""
    parts = []
    for k, v in c.params.items():
        if isinstance(v, (str, int)):
            parts.append(f"{k} {v}")
        else:
            ci = c.ci95.get(k)
            parts.append(f"{k} = {v:.4g}" + (f" (95 % {ci[0]:.3g} .. {ci[1]:.3g})" if ci else ""))
    return ", ".join(parts)


def _main_channel(c, base_ratios):
    best, gain = None, -np.inf
    for ch, r in c.block_ratios.items():
        g = base_ratios[ch] - r
        if g > gain:
            best, gain = ch, g
    return best


def baseline_ratios(base: dict) -> dict:
    """Per-channel block ratio of the baseline as the verdict judges it (with the validation-span
    recalibration where it was done)."""
    return {ch: st["block_ratio"] for ch, st in base.get("structure", base["stats"]).items()}


def judge(base: dict, cands: list, where: list) -> tuple[Verdict, object]:
    """The verdict from the baseline and the candidates (module docstring).

    Parameters
    ----------
    base : dict
        The baseline's held-out evaluation (``stats``; ``structure`` where judged).
    cands : list of Candidate
        Every form tried; ``explains`` and ``why_not`` are set on each.
    where : list of dict
        The baseline's mismatch windows (:func:`.mismatch.mismatch_windows`), said by an
        ``unexplained`` verdict.

    Returns
    -------
    (Verdict, Candidate or None)
        The verdict and the named candidate (None unless one effect is named).
    """
    base_ratios = baseline_ratios(base)
    flagged = {ch: r for ch, r in base_ratios.items() if np.isfinite(r) and r > MISMATCH_RATIO}
    ranked = sorted(cands, key=lambda c: -c.heldout_chi2_gain)
    significant = [c for c in ranked if c.heldout_chi2_gain >= SIGNIFICANT_GAIN]
    # evidence of a mismatch beyond noise and recalibration: structure the validation-span
    # recalibration leaves, or a significant candidate that also gains beyond that recalibration
    evidence = [c for c in significant if (c.recalibrated_chi2_gain if c.recalibrated_chi2_gain is not None
                                           else -np.inf) >= SIGNIFICANT_GAIN and has_own_signature(c)[0]]
    for c in ranked:
        c.explains, c.why_not = explains(c)
    if not flagged and not evidence and not any(c.explains for c in ranked):
        st = ("no mismatch beyond noise once the modelled parameters are recalibrated: every balance residual is "
              "at the sensors' noise level on held-out data (block ratios "
              + ", ".join(f"{ch} {r:.2f}" for ch, r in base_ratios.items()) + ")")
        if ranked:
            b = ranked[0]
            st += (f"; no catalogue effect explains anything beyond that (best candidate {b.effect}, held-out "
                   f"gain {b.heldout_chi2_gain:.0f}: {b.why_not or 'not significant'})")
        return Verdict("none", {}, st), None
    good = [c for c in ranked if c.explains]
    # one row per effect: its best form (a second form of the same effect is no rival); a more
    # elaborate form (higher rank) only when it beats the simpler ones by more than the tie margin
    rivals = []
    for name in dict.fromkeys(c.effect for c in good):
        forms = [c for c in good if c.effect == name]
        best = forms[0]
        close = [c for c in forms if c.heldout_chi2_gain >= (1.0 - TIE) * best.heldout_chi2_gain]
        pick = min(close, key=lambda c: (c.variant.rank, -c.heldout_chi2_gain))
        pick.close_forms = [c for c in close if c is not pick]
        rivals.append(pick)
    rivals.sort(key=lambda c: -c.heldout_chi2_gain)
    if rivals:
        top = rivals[0]
        stronger = [c for c in significant if not c.explains and c.effect != top.effect and is_evidence(c)[0]
                    and c.heldout_chi2_gain > (1.0 + TIE) * top.heldout_chi2_gain]
        if stronger:  # more evidence than the explaining effect carries: judged as a sum (selection.py)
            s = stronger[0]
            st = (f"no single effect carries the evidence: {top.effect} leaves every balance at the noise level "
                  f"(held-out gain {top.heldout_chi2_gain:.0f}), but {s.effect} gains more on held-out data "
                  f"({s.heldout_chi2_gain:.0f}) and {s.why_not or 'does not explain it alone'}")
            return Verdict("unexplained", {}, st, where=where[:3], closest=s.effect), None
        ties = [c for c in rivals[1:] if ties_with(c, top)]
        ch = _main_channel(top, base_ratios)
        what = (f"{top.effect}" + (f" ({top.form})" if top.form else "") + f": {statement_params(top)}; "
                f"held-out chi-square gain {top.heldout_chi2_gain:.0f}, {CHANNEL_WORDS[ch]} block ratio "
                f"{base_ratios[ch]:.2f} -> {top.block_ratios[ch]:.2f}, every balance at the noise level after it")
        if not ties:
            v = Verdict(top.effect, top.params, what, channel=ch, separating_test=top.separating_test,
                        evidence={"heldout_chi2_gain": top.heldout_chi2_gain, "block_ratio_before": base_ratios,
                                  "block_ratio_after": top.block_ratios})
            if top.close_forms:
                v.statement += ("; the recording does not separate its forms: " + "; ".join(
                    f"{c.form} ({statement_params(c)}, gain {c.heldout_chi2_gain:.0f})" for c in top.close_forms))
                v.other_forms = [{"form": c.form, "params": c.params} for c in top.close_forms]
            lookalikes = list({c.effect: c for c in reversed(ranked) if c.effect in top.lookalikes}.values())
            lookalikes.sort(key=lambda c: -c.heldout_chi2_gain)
            if lookalikes:
                v.statement += "; look-alikes ruled out: " + "; ".join(
                    f"{c.effect} ({c.why_not or 'gain %.0f' % c.heldout_chi2_gain})" for c in lookalikes[:3])
            v.effects = [NamedEffect(top.effect, top.params, what, top.heldout_chi2_gain, candidate=top)]
            v.chosen = [top]
            return v, top
        group = sorted([top] + ties, key=lambda c: (c.kind != "sensor", -c.heldout_chi2_gain))
        names = [c.effect for c in group]
        v = Verdict("ambiguous", top.params,
                    (f"ambiguous between {' and '.join(names)}: each removes the mismatch on held-out data "
                     f"(chi-square gains " + ", ".join(f"{c.heldout_chi2_gain:.0f}" for c in group)
                     + f"); leading: {what}. Separating test: {top.separating_test}"),
                    channel=ch, separating_test=top.separating_test,
                    evidence={"heldout_chi2_gain": {c.effect: c.heldout_chi2_gain for c in group}},
                    between=names, leading=top.effect)
        return v, None
    # a mismatch nothing explains: where, and what came closest
    closest = significant[0] if significant else (ranked[0] if ranked else None)
    st = "the model misses the recording"
    if where:
        w = where[0]
        st += (f", most in the {CHANNEL_WORDS[w['channel']]} ({w['regime']}, {w['t_start']:.1f}-{w['t_end']:.1f} s, "
               f"block ratio {w['excess_over_noise']:.1f})")
    elif flagged:
        ch = max(flagged, key=flagged.get)
        st += f", most in the {CHANNEL_WORDS[ch]} (block ratio {flagged[ch]:.2f} over the validation span)"
    st += ", and no catalogue effect removes it on held-out data"
    if closest is not None and closest.heldout_chi2_gain > 0:
        st += (f"; closest: {closest.effect} ({statement_params(closest)}, held-out gain "
               f"{closest.heldout_chi2_gain:.0f}, but {closest.why_not or 'it is not significant'})")
    return Verdict("unexplained", {}, st, where=where[:3], closest=closest.effect if closest is not None else None), None


def _params_words(params: dict, ci: dict) -> str:
    parts = []
    for k, v in params.items():
        if isinstance(v, (str, int)):
            parts.append(f"{k} {v}")
        else:
            c = ci.get(k)
            parts.append(f"{k} = {v:.4g}" + (f" (95 % {c[0]:.3g} .. {c[1]:.3g})" if c else ""))
    return ", ".join(parts)


def _named_effects(members, gains, model, n_components) -> list:
    """A NamedEffect per (Effect, Variant, params, ci95) of ``members``, with its gain on top of the
    other components of the joint ``model`` (``n_components`` in all)."""
    return [NamedEffect(e.name, p, f"{e.name}" + (f" ({v.label})" if v.label else "") + f": {_params_words(p, ci)};"
                        f" held-out chi-square gain {gains.get(e.name, 0.0):.0f} on top of the other"
                        f"{'s' if n_components > 2 else ''}", gains.get(e.name, 0.0), candidate=model)
            for e, v, p, ci in members]


def _ambiguous_model(base_ratios, model, order, gains, ties, total, steps) -> Verdict:
    """The verdict of a joint model that explains the recording but with a member that a rival fits as
    well in its place (:func:`.selection.forward_selection`'s ``ties``): ``ambiguous`` between the
    first tied member and its rivals; the members that are separated from every rival are named
    (``effects``), the tied ones are not."""
    from .effects import by_name

    e = next(e for e, *_ in order if e.name in ties)
    group = sorted([e.name] + list(ties[e.name]), key=lambda n: by_name(n).kind != "sensor")  # sensor artefacts first
    named = _named_effects([t for t in order if t[0].name not in ties], gains, model, len(order))
    st = (f"ambiguous between {' and '.join(group)} on the joint model: each fits as well in the place of the "
          f"other with the rest of the model in place (within the tie margin), and together with "
          + (" and ".join(n.effect for n in named) if named else "the other effects")
          + f" the model leaves every balance at the noise level (held-out chi-square gain {total:.0f})")
    if named:
        st += "; named: " + "; ".join(n.statement for n in named)
    st += f". Separating test: {e.separating_test}"
    if steps:
        st += "; selection: " + "; ".join(steps)
    ch = _main_channel(model, base_ratios)
    return Verdict("ambiguous", {}, st, channel=ch, separating_test=e.separating_test,
                   evidence={"heldout_chi2_gain": total, "gain_on_top_of_the_others": gains,
                             "block_ratio_before": base_ratios, "block_ratio_after": model.block_ratios},
                   between=group, leading=e.name, effects=named)


def judge_model(base: dict, selection: dict, single: Verdict, base_mass: float) -> tuple[Verdict, object]:
    """The verdict of a forward selection (:func:`.selection.forward_selection`).

    Parameters
    ----------
    base : dict
        The baseline's held-out evaluation (with ``structure``).
    selection : dict
        The selection's result: ``model`` (the final Candidate or None), ``members`` ((effect, gain on
        top of the others) per effect), ``steps``.
    single : Verdict
        The single-effect verdict (``unexplained``), kept when the model explains nothing more.
    base_mass : float
        The nominal moving mass [kg] (a payload's parameter is the mass added to it).

    Returns
    -------
    (Verdict, Candidate or None)
        Every effect of the model named (``effects``, the leading one the one the model needs most)
        when the joint model explains the recording (:func:`explains`, applied to the joint model with
        the held-out gain measured against the baseline); else ``single`` with the part the selected
        effects explain said in its statement.
    """
    from .candidates import component_values

    model = selection["model"]
    if model is None or len(model.components) < 2:
        return single, None
    base_ratios = baseline_ratios(base)
    total = selection["total_gain"]
    comps = component_values(model, base_mass)
    gains = dict(selection["members"])
    ok, why = explains(model)
    weakest = min(gains.values()) if gains else 0.0
    words = [f"{e.name}" + (f" ({v.label})" if v.label else "") + f": {_params_words(p, ci)}" for e, v, p, ci in comps]
    ratios_after = model.block_ratios
    if not ok or weakest < SIGNIFICANT_GAIN:
        reason = why or f"one of them adds only {weakest:.0f} on top of the others"
        single.statement += ("; together, " + " and ".join(words) + f" explain part of it (held-out chi-square gain "
                             f"{total:.0f}), but the joint model {reason}")
        return single, None
    order = sorted(comps, key=lambda t: -gains.get(t[0].name, 0.0))
    ties = {n: t for n, t in selection.get("ties", {}).items() if t}
    if ties:
        return _ambiguous_model(base_ratios, model, order, gains, ties, total, selection["steps"]), None
    named = _named_effects(order, gains, model, len(comps))
    lead = order[0]
    ch = _main_channel(model, base_ratios)
    st = ("; ".join(n.statement for n in named) + f". Together they leave every balance at the noise level (held-out "
          f"chi-square gain {total:.0f}; {CHANNEL_WORDS[ch]} block ratio {base_ratios[ch]:.2f} -> "
          f"{ratios_after[ch]:.2f}); no single effect does")
    if selection["steps"]:
        st += "; selection: " + "; ".join(selection["steps"])
    v = Verdict(lead[0].name, lead[2], st, channel=ch, separating_test=lead[0].separating_test,
                evidence={"heldout_chi2_gain": total, "gain_on_top_of_the_others": gains,
                          "block_ratio_before": base_ratios, "block_ratio_after": ratios_after},
                effects=named, chosen=[model])
    return v, model


def proposal_verdict(none: Verdict, proposal: list) -> Verdict:
    """The verdict when the catalogue explains nothing and the baseline's balances look like noise
    (``none``), but a term of the proposal's library gains significantly on held-out data
    (:func:`.proposal.propose`): a mismatch after all, below what the block ratios show (a small leak
    the catalogue was not given). ``unexplained``, with the proposal as the hypothesis.

    Parameters
    ----------
    none : Verdict
        The ``none`` verdict of :func:`judge`.
    proposal : list of Proposal
        The proposal (not empty).

    Returns
    -------
    Verdict
        ``unexplained`` with ``proposal``.
    """
    q = proposal[0]
    st = ("the model misses the recording below what the balances' block ratios show: no catalogue effect "
          f"explains anything, but a term outside the catalogue does on held-out data ({q.term}: {q.words}; "
          f"held-out chi-square gain {q.heldout_chi2_gain:.0f} in the {q.balance} balance); before it: " + none.statement)
    return Verdict("unexplained", {}, st, where=[], closest=None, proposal=list(proposal))

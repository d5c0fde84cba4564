"""Several effects at once: forward selection of catalogue effects, judged on held-out data.

When no single effect explains a recording (:func:`.verdict.judge` says ``unexplained``), the
evidence may still be a sum of effects: a load spring in the force balance and a valve null bias
in the hydraulic one, or a leak and a flow asymmetry in the same chambers. Then

1. the **leader** is the round's best candidate that *qualifies* (:func:`qualifies`: a significant
   held-out gain, an effect that moves the prediction, a main parameter off its neutral value),
   whatever structure it leaves;
2. every other effect's forms are fitted **on top of** the model so far (its effects' parameters
   and the calibration free jointly, :meth:`.evaluation.Evaluator.adding_to`), and the best addition
   that qualifies *on top of the model* (its gain measured against the model's held-out chi-square,
   not the baseline's) joins it;
3. **look-alikes on the joint model**: each earlier member is tried against its replacements (the
   first round's qualifying candidates and its look-alikes) with the rest of the model in place;
   a replacement that fits the joint model better by more than the tie margin takes its place (a
   deadband that imitated a leak and an asymmetry together loses to the leak once the asymmetry is
   in); a member whose gain on top of the others is no longer significant is dropped;
   a replacement that fits within the tie margin of the member (neither clearly better) makes the
   member **tied** with it: the recording does not say which of the two it is, so the verdict will
   not name either (:func:`.verdict.judge_model` says ``ambiguous``); the same holds for an addition
   with a rival addition within the tie margin (a pressure-sensor offset and a payload on top of a
   supply drop both add the same constant force);
4. steps 2-3 repeat until the joint model leaves every balance at the noise level (block ratio at
   most ``EXPLAINED_RATIO``) or no addition qualifies, at most :data:`MAX_EFFECTS` effects.

The model is then named only if it explains the recording (:func:`.verdict.explains`, applied to
the whole model); otherwise the verdict stays ``unexplained`` and says which effects explain part
of it.
"""
from __future__ import annotations

from .candidates import cross_validate, fit_round, judge_structure
from .evaluation import Evaluator
from .thresholds import TIE
from .verdict import is_evidence, leftover_structure, ties_with

MAX_EFFECTS = 3  # effects in one model at most


def qualifies(c) -> tuple[bool, str]:
    """Whether candidate ``c`` is evidence of an effect whatever else it leaves (:func:`.verdict.is_evidence`)."""
    return is_evidence(c)


def _names(model) -> set:
    return {e.name for e, _ in model.components}


def _best_qualifying(cands):
    good = [c for c in cands if qualifies(c)[0]]
    return max(good, key=lambda c: c.heldout_chi2_gain) if good else None


def _tied(best, cands) -> list:
    """Effects (other than ``best``'s) with a qualifying candidate among ``cands`` that ties with
    ``best`` (:func:`.verdict.ties_with`, the rule of the single-effect verdict)."""
    out = []
    for c in sorted(cands, key=lambda c: -c.heldout_chi2_gain):
        if c.effect != best.effect and c.effect not in out and ties_with(c, best) and qualifies(c)[0]:
            out.append(c.effect)
    return out


def _refit_without(ev: Evaluator, model, member: int, round1, base: dict, fold2):
    """The model's components but ``member``, refitted from the baseline in order (each added on top
    of the previous one; a single one is its first-round candidate): the model the replacement of
    ``member`` is tried on."""
    rest = [comp for i, comp in enumerate(model.components) if i != member]
    if len(rest) == 1:
        same = [c for c in round1 if c.definition is rest[0][0] and c.variant is rest[0][1]]
        if same:
            return same[0]
    current = None
    for eff, var in rest:
        cands = fit_round(ev, [eff], base if current is None else current.heldout_eval, log=None,
                          added_to=current, screen=current is not None)
        cands = [c for c in cands if c.variant is var] or cands
        cross_validate(fold2, cands)
        current = max(cands, key=lambda c: c.heldout_chi2_gain)
    return current


def forward_selection(ev: Evaluator, effects, base: dict, base_struct: dict, round1: list, fold2, log=None) -> dict:
    """Forward selection (module docstring) from the first round's candidates.

    Parameters
    ----------
    ev : Evaluator
        The calibrated evaluator.
    effects : list of Effect
        The catalogue tried.
    base : dict
        The baseline's held-out evaluation.
    base_struct : dict
        The baseline's validation-span structure (:meth:`.evaluation.Evaluator.structure`).
    round1 : list of Candidate
        The first round (single effects on the baseline).
    fold2 : SecondFold
        The second fold (:class:`.candidates.SecondFold`): every addition's held-out gain is summed
        over both folds, as the first round's.
    log : callable, optional
        Progress sink.

    Returns
    -------
    dict
        ``model``: the final Candidate (its ``components`` the selected effects) or None; ``steps``:
        one line per decision; ``members``: per selected effect the Candidate that added it and its
        gain on top of the others; ``tried``: every candidate fitted on top of a model.
    """
    say = log or (lambda m: None)
    by_name = {e.name: e for e in effects}
    leader = _best_qualifying(round1)
    steps, tried, ties = [], [], {}
    if leader is None:
        return {"model": None, "steps": ["no candidate qualifies as evidence of an effect"], "members": [],
                "tried": tried, "total_gain": 0.0, "ties": ties}
    model = leader
    steps.append(f"leader {leader.label}: held-out gain {leader.heldout_chi2_gain:.0f}")
    say(f"diagnose: forward selection: leader {leader.label} (held-out gain {leader.heldout_chi2_gain:.0f})")
    while len(model.components) < MAX_EFFECTS and not _white(model):
        others = [e for e in effects if e.name not in _names(model)]
        adds = fit_round(ev, others, model.heldout_eval, log=None, added_to=model, screen=True)
        cross_validate(fold2, adds, top=5)
        tried += adds
        best = _best_qualifying(adds)
        if best is None:
            top = max(adds, key=lambda c: c.heldout_chi2_gain) if adds else None
            steps.append("no addition qualifies on top of " + " + ".join(sorted(_names(model)))
                         + (f" (best {top.label}: {qualifies(top)[1]})" if top is not None else ""))
            break
        judge_structure(ev, [best], model.structure_eval or _structure_of(ev, model, base_struct), top=1)
        steps.append(f"added {best.label}: held-out gain {best.heldout_chi2_gain:.0f} on top of "
                     + " + ".join(sorted(_names(model))))
        ties[best.effect] = _tied(best, adds)
        if ties[best.effect]:
            steps.append(f"{best.effect} tied with {', '.join(ties[best.effect])} on top of "
                         + " + ".join(sorted(_names(model))) + " (within the tie margin)")
        say(f"diagnose: forward selection: + {best.label} (held-out gain {best.heldout_chi2_gain:.0f} on top)")
        model = best
        model = _look_alikes_on_the_joint_model(ev, model, round1, by_name, base, base_struct, steps, tried, say, fold2,
                                                ties)
    if not model.structure_eval:
        _structure_of(ev, model, base_struct)
    total = float(base["chi2"] - model.heldout_eval["chi2"] + fold2.base["chi2"] - fold2.evaluate(model)[1]["chi2"])
    names = _names(model)
    return {"model": model, "steps": steps, "members": member_gains(ev, model, base, round1, fold2), "tried": tried,
            "total_gain": total, "ties": {n: [r for r in t if r not in names] for n, t in ties.items() if n in names}}


def _white(model) -> bool:
    """Whether what ``model`` leaves is noise (:func:`.verdict.leftover_structure`: block ratios and, in
    the balances it touches, the command correlation; a friction drift can whiten the block means and
    still leave a command-shaped remainder that a leak beside it carries)."""
    return not leftover_structure(model)


def _structure_of(ev: Evaluator, model, base_struct: dict) -> dict:
    """The validation-span structure of a model (computed once, kept on it)."""
    if not model.structure_eval:
        judge_structure(ev, [model], base_struct, top=1)
    return model.structure_eval or base_struct


def _look_alikes_on_the_joint_model(ev, model, round1, by_name, base, base_struct, steps, tried, say, fold2, ties):
    """Each earlier member against its replacements, with the rest of the model in place (module
    docstring, step 3); ``ties`` (effect -> tied rivals) is updated for every member judged."""
    for i, (eff, var) in enumerate(model.components[:-1]):
        rivals = {c.effect for c in round1 if qualifies(c)[0]} | set(eff.lookalikes)
        rivals = [by_name[n] for n in sorted(rivals) if n in by_name and n not in _names(model)]
        if not rivals:
            continue
        rest = _refit_without(ev, model, i, round1, base, fold2)
        back = fit_round(ev, [eff], rest.heldout_eval, added_to=rest, screen=True)
        alts = fit_round(ev, rivals, rest.heldout_eval, added_to=rest, screen=True)
        cross_validate(fold2, back + alts)
        tried += alts
        mine = max(back, key=lambda c: c.heldout_chi2_gain)
        best = _best_qualifying(alts)
        if best is not None and best.heldout_chi2_gain > (1.0 + TIE) * mine.heldout_chi2_gain:
            ties.pop(eff.name, None)
            ties[best.effect] = _tied(best, alts + back)
            steps.append(f"{best.label} replaces {eff.name} on the joint model (held-out gain {best.heldout_chi2_gain:.0f} "
                         f"against {mine.heldout_chi2_gain:.0f} with the rest in place)")
            say(f"diagnose: forward selection: {best.label} replaces {eff.name} on the joint model")
            judge_structure(ev, [best], base_struct, top=1)
            return best
        ties[eff.name] = _tied(mine, alts)
        if ties[eff.name]:
            steps.append(f"{eff.name} tied with {', '.join(ties[eff.name])} on the joint model (held-out gains "
                         + ", ".join(f"{c.heldout_chi2_gain:.0f}" for c in [mine] + [a for a in alts if a.effect in ties[eff.name]])
                         + " with the rest in place)")
        if not qualifies(mine)[0]:
            ties.pop(eff.name, None)
            steps.append(f"{eff.name} dropped: {qualifies(mine)[1]} on top of the rest")
            judge_structure(ev, [rest], base_struct, top=1)
            return rest
    return model


def member_gains(ev: Evaluator, model, base: dict, round1, fold2) -> list:
    """Per selected effect: (effect name, held-out gain of the effect on top of all the others) --
    how much the joint model loses without it; the leading effect is the one with the largest."""
    if model is None:
        return []
    if len(model.components) == 1:
        return [(model.effect, model.heldout_chi2_gain)]
    out = []
    for i, (eff, _) in enumerate(model.components):
        rest = _refit_without(ev, model, i, round1, base, fold2)
        g2 = fold2.evaluate(rest)[1]["chi2"] - fold2.evaluate(model)[1]["chi2"]
        out.append((eff.name, float(rest.heldout_eval["chi2"] - model.heldout_eval["chi2"] + g2)))
    return out

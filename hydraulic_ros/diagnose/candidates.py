"""Candidates: every form of every catalogue effect fitted on the fit span (on top of the calibrated
baseline, or of a model of effects already selected) and evaluated on the held-out validation span.
"""
from __future__ import annotations

from contextlib import nullcontext

from .channels import CHANNELS
from .evaluation import Evaluator
from .result import Candidate

POLISHED = 3  # best candidates (held-out gain) of a round refitted jointly with their calibration, longer
STRUCTURE_CANDIDATES = 5  # candidates (best held-out gains) whose structure is judged
PUBLIC_STATS = ("rms_over_noise", "block_ratio", "xcorr_u", "n", "chi2")


def public_stats(st: dict) -> dict:
    """The per-channel statistics a report shows."""
    return {k: v for k, v in st.items() if k in PUBLIC_STATS}


def new_candidate(eff, var, added_to=None) -> Candidate:
    """An unfitted :class:`~.result.Candidate` of one form of ``eff`` (on top of ``added_to``'s model)."""
    prev = list(added_to.components) if added_to is not None else []
    return Candidate(effect=eff.name, kind=eff.kind, form=var.label, subsystems=list(eff.subsystems),
                     signature=eff.signature, separating_test=eff.separating_test, lookalikes=list(eff.lookalikes),
                     definition=eff, variant=var, components=prev + [(eff, var)], added_to=added_to)


def fill_candidate(ev: Evaluator, c: Candidate, r, ho: dict, base: dict) -> None:
    """A candidate's fields from a fit ``r`` and its held-out evaluation ``ho``."""
    own = set(c.variant.params)
    model = {p for _, v in c.components for p in v.params}
    c.params = dict(c.variant.report) | {p.name: float(v) for p, v in r.values.items() if p in own}
    c.ci95 = {p.name: [float(a), float(b)] for p, (a, b) in r.ci95.items() if p in own}
    c.recalibrated = {p.name: float(v) for p, v in r.values.items() if p not in model}
    c.heldout_chi2_gain = float(base["chi2"] - ho["chi2"])
    c.channel_gains = {ch: float(base["stats"][ch]["chi2"] - ho["stats"][ch]["chi2"]) for ch in CHANNELS}
    c.effect_size = ev.effect_size(ho, base, periodic=c.definition.periodic)
    c.heldout = {ch: public_stats(ho["stats"][ch]) for ch in CHANNELS}
    c.fit = ev.nrmse(ho["res"], r.params)
    c.evaluations = r.nfev
    c.heldout_eval, c.fit_result = ho, r


def say_candidate(say, c: Candidate, ho: dict) -> None:
    """One progress line for candidate ``c``: its parameters, held-out gain and block ratios."""
    vals = {k: v for k, v in c.params.items() if not isinstance(v, str)}
    say(f"diagnose: {c.effect:30s} {c.form:12s} " + ", ".join(f"{k} = {v:.4g}" for k, v in vals.items())
        + f"  held-out gain {c.heldout_chi2_gain:.0f}, block ratios "
        + " ".join(f"{ho['stats'][ch]['block_ratio']:.2f}" for ch in CHANNELS))


def fit_round(ev: Evaluator, effects, base: dict, log=None, added_to: Candidate | None = None,
              screen: bool = False) -> list:
    """Every form of every effect in ``effects``, fitted and held-out evaluated.

    Parameters
    ----------
    ev : Evaluator
        The recording's evaluator (calibrated).
    effects : list of Effect
        The effects tried.
    base : dict
        The held-out evaluation the gains are measured against (the baseline's, or ``added_to``'s).
    log : callable, optional
        Progress sink, one line per candidate.
    added_to : Candidate, optional
        The model the candidates are added to (forward selection); None: the calibrated baseline.
    screen : bool
        True: the profiled fit only for each form, the joint refinement for the best
        :data:`POLISHED` (a cheaper round for forward selection).

    Returns
    -------
    list of Candidate
        One per form; the best :data:`POLISHED` polished jointly (kept when that lowers their
        held-out chi-square).
    """
    say = log or (lambda m: None)
    ctx = ev.adding_to(added_to) if added_to is not None else nullcontext()
    cands = []
    with ctx:
        for eff in effects:
            for var in eff.variants:
                r = ev.fit_candidate(eff, var, refine=not screen)
                c = new_candidate(eff, var, added_to)
                ho = ev.heldout(r.params, r.art, c.model_subsystems, base)
                fill_candidate(ev, c, r, ho, base)
                cands.append(c)
                say_candidate(say, c, ho)
        for c in sorted(cands, key=lambda c: -c.heldout_chi2_gain)[:POLISHED]:
            r = ev.fit_candidate(c.definition, c.variant, polish=True, start=c.fit_result)
            ho = ev.heldout(r.params, r.art, c.model_subsystems, base)
            if ho["chi2"] < c.heldout_eval["chi2"]:
                fill_candidate(ev, c, r, ho, base)
            say(f"diagnose: polished {c.label}: held-out gain {c.heldout_chi2_gain:.0f}")
    return cands


def judge_structure(ev: Evaluator, cands: list, base_struct: dict, top: int = STRUCTURE_CANDIDATES) -> None:
    """The validation-span structure (:meth:`.evaluation.Evaluator.structure`) of the ``top``
    candidates by held-out gain, against ``base_struct`` (the structure of the model they were added
    to): sets ``structure`` and ``recalibrated_chi2_gain``."""
    for c in sorted(cands, key=lambda c: -c.heldout_chi2_gain)[:top]:
        if c.heldout_chi2_gain <= 0:
            continue
        st = ev.structure(c.fit_result.params, c.fit_result.art, c.model_subsystems, base_struct)
        c.structure = {ch: public_stats(st["stats"][ch]) for ch in CHANNELS}
        c.recalibrated_chi2_gain = float(base_struct["chi2"] - st["chi2"])
        c.structure_eval = st


def component_values(c: Candidate, base_mass: float) -> list:
    """Per component of ``c``'s model (every effect in it, in order): (Effect, Variant, params, ci95),
    the values as the model holds them (``base_mass``: the nominal mass a payload adds to)."""
    from .fitting import current_value

    r = c.fit_result
    out = []
    for eff, var in c.components:
        params = dict(var.report) | {p.name: current_value(r.params, r.art, p, base_mass) for p in var.params}
        ci = {p.name: [float(a), float(b)] for p, (a, b) in r.ci95.items() if p in var.params}
        out.append((eff, var, params, ci))
    return out


class SecondFold:
    """The second fold of the two-fold held-out evaluation (fit on the validation span, judged on the
    fit span: :meth:`.evaluation.Evaluator.second_fold`), and every model evaluated on it, cached by
    its components.

    A candidate's held-out gain is the sum over both folds: on the validation span with the fit
    span's parameters (fold 1) and on the fit span with the validation span's (fold 2), each against
    the model it was added to fitted the same way. Every sample of the recording is then held-out
    evidence once, and a parameter's two estimates show whether both halves see the same physics.
    """

    def __init__(self, ev: Evaluator):
        self.ev = ev.second_fold()
        self.base = self.ev.heldout(*self.ev.cal)
        self._cache = {(): (None, self.base)}

    def evaluate(self, c: Candidate):
        """(FitResult, held-out evaluation) of ``c``'s whole model on the second fold (fitted there
        jointly with the calibration, from ``c``'s first-fold values)."""
        from .evaluation import FIT_ITERATIONS, free_parameter, union_subsystems
        from .fitting import apply_values, fit

        key = tuple((id(e), id(v)) for e, v in c.components)
        if key in self._cache:
            return self._cache[key]
        ev = self.ev
        params, art = ev.cal
        fixed = {free_parameter(t): val for _, v in c.components for t, val in v.fixed}
        if fixed:
            params, art = apply_values(params, art, fixed, ev.base_mass)
        effects = [e for e, _ in c.components]
        subs = union_subsystems(effects, fit=True)
        free = ev.calibration_params(subs) + [p for _, v in c.components for p in v.params]
        start = [c.fit_result.values.get(p) for p in free]
        r = fit(ev.model, params, art, free, subs, start=start, max_iter=FIT_ITERATIONS, base_mass=ev.base_mass)
        r = ev.recalibrate_rest(effects, r)
        ho = ev.heldout(r.params, r.art, c.model_subsystems, self.base)
        self._cache[key] = (r, ho)
        return r, ho

    def gain(self, c: Candidate) -> tuple:
        """(second-fold held-out gain of ``c`` over the model it was added to, its parameters there)."""
        _, ho = self.evaluate(c)
        if c.added_to is None:
            ref = self.base
        else:
            ref = self.evaluate(c.added_to)[1]
        r = self._cache[tuple((id(e), id(v)) for e, v in c.components)][0]
        own = set(c.variant.params)
        return float(ref["chi2"] - ho["chi2"]), {p.name: float(v) for p, v in r.values.items() if p in own}


CROSS_VALIDATED = 8  # candidates of a round (best first-fold gains) judged on the second fold too


def cross_validate(fold2: SecondFold, cands: list, top: int = CROSS_VALIDATED) -> None:
    """Add the second-fold gain to the held-out gain of the ``top`` candidates by first-fold gain
    (``fold_gains``: [first, second]; ``params_second_fold``: the parameters fitted on the validation
    span). The others keep their first fold's gain alone: weaker than the ``top`` there, they are
    judged as if the second fold had shown nothing."""
    for c in sorted(cands, key=lambda c: -(c.fold_gains[0] if c.fold_gains else c.heldout_chi2_gain))[:top]:
        if c.fold_gains:
            continue
        g2, p2 = fold2.gain(c)
        c.fold_gains = [c.heldout_chi2_gain, g2]
        c.params_second_fold = p2
        c.heldout_chi2_gain = c.fold_gains[0] + g2

"""Typed results of a diagnosis: :class:`Candidate`, :class:`NamedEffect`, :class:`Proposal`,
:class:`Verdict` and :class:`Diagnosis` (after scipy's ``OdeResult``: named fields, a ``to_json()``
giving the ``report.json`` layout of the design page, and ``plot()``).

Fields that carry working objects (the effect definition, the fit, the held-out residuals) are
excluded from ``to_json()``; everything a user reads is a plain field.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field, fields

import numpy as np

from .channels import CHANNEL_UNITS, CHANNELS

_HIDDEN = {"hidden": True}


def _hidden(default=None, factory=None):
    """A dataclass field left out of ``to_json()`` and ``repr``."""
    if factory is not None:
        return field(default_factory=factory, repr=False, compare=False, metadata=_HIDDEN)
    return field(default=default, repr=False, compare=False, metadata=_HIDDEN)


def _public_fields(obj) -> dict:
    """The fields of a result dataclass that ``to_json()`` writes (``None`` optional fields left out)."""
    out = {}
    for f in fields(obj):
        if f.metadata.get("hidden"):
            continue
        v = getattr(obj, f.name)
        if v is None and f.metadata.get("optional"):
            continue
        out[f.name] = v.to_json() if hasattr(v, "to_json") else v
    return out


def _optional(default=None):
    return field(default=default, metadata={"optional": True})


@dataclass
class Candidate:
    """One form of one catalogue effect, fitted on the fit span and judged on held-out data.

    Attributes
    ----------
    effect, kind, form : str
        Effect name, ``sensor``/``valve``/``plant``, and the form (``""``, ``laminar``, ``p1``, ...).
    subsystems : list of str
        The balances the effect shows in.
    params : dict
        The effect's fitted parameters in their units (plus report keys such as ``channel``).
    ci95 : dict
        95 % intervals of the fitted parameters.
    recalibrated : dict
        Calibration parameters re-fitted beside the effect.
    heldout_chi2_gain : float
        How much the candidate lowers the whitened chi-square sum of the validation span's residuals
        below the recalibrated baseline (dimensionless).
    effect_size : float
        How far it moves the held-out prediction, in block-noise levels.
    heldout : dict
        Per-channel held-out statistics (``block_ratio``, ``xcorr_u``, ``rms_over_noise``, ``n``, ``chi2``).
    fit : dict
        Per-channel held-out NRMSE.
    structure : dict or None
        Held-out statistics with the calibration re-fitted on the validation span (judged candidates).
    explains : bool
        Whether it explains the mismatch (:func:`.verdict.explains`); ``why_not`` the reason if not.
    """

    effect: str
    kind: str
    form: str
    subsystems: list
    signature: str
    separating_test: str
    lookalikes: list
    params: dict = field(default_factory=dict)
    ci95: dict = field(default_factory=dict)
    recalibrated: dict = field(default_factory=dict)
    heldout_chi2_gain: float = 0.0
    effect_size: float = 0.0
    heldout: dict = field(default_factory=dict)
    fit: dict = field(default_factory=dict)
    evaluations: int = 0
    structure: dict | None = _optional()
    recalibrated_chi2_gain: float | None = _optional()
    fold_gains: list = field(default_factory=list)  # held-out gain of each fold (validation span, fit span)
    channel_gains: dict = field(default_factory=dict)  # the first fold's held-out gain per channel
    params_second_fold: dict = field(default_factory=dict)  # its parameters fitted on the validation span
    explains: bool = False
    why_not: str = ""
    definition: object = _hidden()  # the Effect (effects/base.py)
    variant: object = _hidden()  # its Variant
    components: list = _hidden(factory=list)  # (Effect, Variant) of the whole model, this one last
    added_to: object = _hidden()  # the Candidate this one was fitted on top of (forward selection), or None
    structure_eval: dict = _hidden(factory=dict)  # its validation-span structure evaluation, where judged

    @property
    def label(self) -> str:
        """``effect`` and ``form`` in words."""
        return f"{self.effect} {self.form}".strip()

    @property
    def model_subsystems(self) -> tuple:
        """The balances the whole model (every component) shows in, in :data:`~.channels.SUBSYSTEMS` order."""
        from .channels import SUBSYSTEMS

        wanted = {s for e, _ in self.components for s in e.subsystems} or set(self.subsystems)
        return tuple(s for s in SUBSYSTEMS if s in wanted)
    heldout_eval: dict = _hidden(factory=dict)  # {"res", "stats", "chi2"} on the validation span
    fit_result: object = _hidden()  # the FitResult (params, art, values, ci95)
    close_forms: list = _hidden(factory=list)  # other forms of the same effect within the tie margin

    @property
    def judged_stats(self) -> dict:
        """Per-channel statistics the verdict judges: with the calibration re-fitted on the validation
        span where that was done (``structure``), else as predicted (``heldout``)."""
        return self.structure if self.structure is not None else self.heldout

    @property
    def block_ratios(self) -> dict:
        """Per-channel block ratio of what the candidate leaves (:attr:`judged_stats`)."""
        return {ch: st["block_ratio"] for ch, st in self.judged_stats.items()}

    @property
    def main_parameter(self):
        """The :class:`~.fitting.Param` of the form's main parameter."""
        return self.variant.params[0]

    def to_json(self) -> dict:
        """Its ``report.json`` form: public fields as JSON-ready values (hidden working objects left out)."""
        return _public_fields(self)


@dataclass
class NamedEffect:
    """One effect the verdict names (``verdict.effects``): ``effect``, its ``params`` and a ``statement``."""

    effect: str
    params: dict
    statement: str
    heldout_chi2_gain: float = 0.0
    candidate: Candidate | None = _hidden()

    def to_json(self) -> dict:
        """Its ``report.json`` form: public fields as JSON-ready values (hidden working objects left out)."""
        return _public_fields(self)


@dataclass
class Proposal:
    """A term outside the catalogue that explains what is left (a hypothesis, never the verdict).

    Attributes
    ----------
    balance : str
        ``valve``, ``hydraulic p1``, ``hydraulic p2``, ``force`` or ``sensor``.
    term : str
        The term's name in the library (:mod:`.proposal`).
    words : str
        The term in plain words ("a flow out of chamber 1 to tank proportional to p1").
    unit : str
        The coefficient's unit.
    coefficient : float
        Fitted on the fit span, with its 95 % interval ``ci95``.
    heldout_chi2_gain : float
        Held-out gain of the term on top of the model the verdict ends with.
    fit_before, fit_after : dict
        Held-out NRMSE of the balance's channels without and with the term.
    fitted_with : dict
        What was fitted beside a joint force term (``constant_force_N`` [N]; the calibration
        ``alpha0`` [N], ``alpha1`` [N], ``alpha2`` [N s/m], ``sigma1`` [N s/m]); empty for a regression term.
    """

    balance: str
    term: str
    words: str
    unit: str
    coefficient: float
    ci95: list
    heldout_chi2_gain: float
    fit_before: dict
    fit_after: dict
    block_ratio_before: dict = field(default_factory=dict)
    block_ratio_after: dict = field(default_factory=dict)
    fitted_with: dict = field(default_factory=dict)  # fitted beside the term: a constant force [N], the calibration

    def to_json(self) -> dict:
        """Its ``report.json`` form: public fields as JSON-ready values (hidden working objects left out)."""
        return _public_fields(self)


@dataclass
class Verdict:
    """What the held-out evidence allows to be said (:mod:`.verdict`).

    ``effect`` is the leading named effect, ``none``, ``ambiguous`` or ``unexplained``; ``effects``
    lists every named effect (several effects at once); ``proposal`` terms from outside the catalogue
    that explain what is left (hypotheses, printed as such, never written as parameters).
    """

    effect: str
    params: dict
    statement: str
    channel: str | None = _optional()
    separating_test: str | None = _optional()
    evidence: dict | None = _optional()
    other_forms: list | None = _optional()
    between: list | None = _optional()
    leading: str | None = _optional()
    where: list | None = _optional()
    closest: str | None = _optional()
    effects: list = field(default_factory=list)  # NamedEffect
    proposal: list = field(default_factory=list)  # Proposal
    chosen: list = _hidden(factory=list)  # the named Candidates, leading first

    @property
    def named(self) -> bool:
        """True when the verdict names at least one effect."""
        return bool(self.effects)

    def to_json(self) -> dict:
        """Its ``report.json`` form: public fields as JSON-ready values (hidden working objects left out)."""
        out = _public_fields(self)
        out["effects"] = [e.to_json() for e in self.effects]
        out["proposal"] = [p.to_json() for p in self.proposal]
        return out


@dataclass
class Diagnosis:
    """The result of :func:`.engine.diagnose` on one recording.

    ``to_json()`` is ``report.json`` (design page: validation, calibration, baseline, mismatch,
    candidates, verdict, improved, plus the sensor artefacts, detection limits and the written
    parameters); :meth:`plot` writes the residual and held-out figures.
    """

    recording: dict
    noise: dict
    sensor_artefacts: dict
    validation: dict
    fit_span: dict
    method: dict
    calibration: dict
    baseline: dict
    mismatch: list
    candidates: list  # Candidate, the best form of each effect, best held-out gain first
    forms_tried: list
    selection: dict | None
    verdict: Verdict
    detection_limits: dict
    supply: dict | None
    improved: dict
    parameters: dict
    wall_s: float
    evaluator: object = _hidden()  # the Evaluator (balance model, calibrated baseline)
    base_eval: dict = _hidden(factory=dict)  # the baseline's held-out residuals
    improved_eval: dict = _hidden(factory=dict)  # the verdict model's held-out residuals

    def to_json(self) -> dict:
        """Its ``report.json`` form: public fields as JSON-ready values (hidden working objects left out)."""
        out = _public_fields(self)
        out["candidates"] = [c.to_json() for c in self.candidates]
        out["verdict"] = self.verdict.to_json()
        return out

    def plot(self, out_dir: str) -> list:
        """``residuals.png`` (validation-span residual of each balance, baseline and verdict model, with
        50 ms block means) and ``heldout.png`` (measured against predicted) in ``out_dir``.

        Parameters
        ----------
        out_dir : str
            Folder (must exist).

        Returns
        -------
        list of str
            The files written.
        """
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        m = self.evaluator.model
        base, imp = self.base_eval, self.improved_eval
        sp = m.spans["val"]
        t = m.rec.t
        widx = m.window_index(sp.windows)
        fig, axs = plt.subplots(4, 1, figsize=(11, 10), sharex=True)
        for ax, c in zip(axs, CHANNELS):
            for lab, res, col in (("baseline (recalibrated)", base["res"][c], "C0"),
                                  ("verdict model", imp["res"][c], "C2")):
                r = np.asarray(res)
                tt = t[widx] if r.ndim == 2 else t[sp.start:sp.stop]
                ax.plot(tt.ravel(), r.ravel(), ",", color=col, alpha=0.4)
                rb = np.convolve(np.nan_to_num(r.ravel()), np.ones(50) / 50, mode="same")
                ax.plot(tt.ravel(), rb, lw=1.0, color=col, label=lab)
            for mm in self.mismatch:
                if mm["channel"] == c:
                    ax.axvspan(mm["t_start"], mm["t_end"], color="C3", alpha=0.15)
            ax.set_ylabel(f"{c} residual [{CHANNEL_UNITS[c]}]")
        axs[0].legend(loc="upper right")
        axs[-1].set_xlabel("t [s] (validation span)")
        fig.suptitle(f"balance residuals; verdict {self.verdict.effect}")
        files = [os.path.join(out_dir, "residuals.png")]
        fig.savefig(files[-1], dpi=80)
        plt.close(fig)
        fig, axs = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
        sl = slice(sp.start, sp.stop)
        axs[0].plot(t[sl], m.x_v[sl], color="k", lw=0.5, label="measured")
        axs[0].plot(t[sl], m.x_v[sl] - base["res"]["x_v"], color="C0", lw=0.8, label="valve model")
        axs[0].set_ylabel("x_v [V]")
        tt = t[widx]
        for ax, c in zip(axs[1:], ("p1", "p2")):
            meas = m.p[c][widx]
            for w in range(tt.shape[0]):
                ax.plot(tt[w], meas[w], color="k", lw=0.4, label="measured" if w == 0 else None)
                ax.plot(tt[w], meas[w] - base["res"][c][w], color="C0", lw=0.8, label="baseline" if w == 0 else None)
                ax.plot(tt[w], meas[w] - imp["res"][c][w], color="C2", lw=0.8, ls="--",
                        label="verdict" if w == 0 else None)
            ax.set_ylabel(f"{c} [Pa]")
        axs[0].legend(loc="upper right")
        axs[1].legend(loc="upper right")
        axs[-1].set_xlabel("t [s] (held-out)")
        files.append(os.path.join(out_dir, "heldout.png"))
        fig.savefig(files[-1], dpi=80)
        plt.close(fig)
        return files

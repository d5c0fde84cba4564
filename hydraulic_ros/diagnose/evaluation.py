"""Fitting and judging models of one recording on its balances: :class:`Evaluator`.

An :class:`Evaluator` holds the recording's :class:`~.model.BalanceModel`, the recalibrated
baseline, and does what every step of the diagnosis needs:

- **calibration** (:meth:`Evaluator.calibrate`): the parameters a user most often has wrong
  (``beta``, ``Cv`` in the hydraulic balance; ``alpha0``, ``alpha1``, ``alpha2``, ``sigma1`` in the
  force balance; never the piston's ``mass``) re-fitted on the fit span, within a factor of
  :data:`CALIBRATION_RANGE` and with a weak prior towards the nominal value;
- **candidate fits** (:meth:`Evaluator.fit_candidate`): one form of an effect fitted on the fit
  span with the calibration profiled out (variable projection), optionally polished jointly;
- **held-out evaluation** (:meth:`Evaluator.heldout`): validation-span residuals and statistics
  against each channel's estimated noise (:mod:`.noise`);
- **structure** (:meth:`Evaluator.structure`): what a model's form leaves once only the calibration
  is re-fitted on the validation span (a calibration extrapolated beyond the fit span's speeds is
  not missing physics);
- linearised helpers that effect modules use to seed their fits (:meth:`Evaluator.linear_fit`,
  :meth:`Evaluator.linear_gain`, :meth:`Evaluator.supply_sensitivity`).
"""
from __future__ import annotations

import sys
from contextlib import contextmanager

import numpy as np

from .channels import CHANNELS, SUBSYSTEMS, channels_of
from .fitting import (LOSS_SCALE, CalibrationProjection, Param, apply_values, current_value, fit, fit_profiled,
                      residual_vector)
from .model import BalanceModel
from .noise import estimate_noise
from .spikes import despike_recording
from .sensors import SensorArtefacts
from .statistics import BLOCK, block_means, channel_statistics

MIN_DURATION = 4.0  # s: shorter recordings have too few windows for a fit span and a validation span
CALIBRATION = (("beta", "hydraulic", "Pa"), ("Cv", "hydraulic", "m^3/(s V sqrt(Pa))"), ("alpha0", "force", "N"),
               ("alpha1", "force", "N"), ("alpha2", "force", "N s/m"), ("sigma1", "force", "N s/m"))
CALIBRATION_RANGE = 3.0  # a calibrated parameter stays within a factor of 3 of its nominal value
CALIBRATION_PRIOR = 0.1  # sd of log(fitted/nominal): where the fit span cannot tell, stay near the nominal
CALIBRATION_ITERATIONS = 8  # Levenberg-Marquardt Jacobians of a calibration fit
PROFILED_ITERATIONS = 3  # ... of a candidate's fit with the calibration profiled out
FIT_ITERATIONS = 3  # ... of its joint refinement with the calibration
POLISH_ITERATIONS = 60  # ... of the best candidates' final joint fit: a cap, LM stops once converged (an 8000 N/m
# spring whose baseline calibration ran to its bounds needed 12 and 41-60 on two recordings; 6 stopped at 7762 and
# 2105 N/m)
STRUCTURE_ITERATIONS = 5  # ... of the validation-span recalibration behind the whiteness judgement
SEEDS_REFINED = 1  # start points refined by the local fit


def union_subsystems(effects, fit: bool = False) -> tuple:
    """The balances a set of effects shows in (``fit``: the ones their parameters are fitted on), in
    :data:`~.channels.SUBSYSTEMS` order."""
    wanted = {s for e in effects for s in ((e.fit_subsystems or e.subsystems) if fit else e.subsystems)}
    return tuple(s for s in SUBSYSTEMS if s in wanted)


def free_parameter(target: str) -> Param:
    """An unbounded Param that sets ``target`` (for perturbations and fixed values)."""
    return Param(target, target, "", -1e30, 1e30, 1.0)


class Evaluator:
    """One recording under diagnosis: the balance model, the recalibrated baseline, candidate fits.

    Parameters
    ----------
    rec : Recording
        The recording (uniformly sampled).
    params : PlantParameters
        The user's model (nominal parameters).
    fit_fraction : float
        Share of the recording, from its start, used for fitting; the rest is held out.
    log : callable, optional
        Progress sink, one line per call (default: stderr).

    Raises
    ------
    ValueError
        When the recording is too short for a fit span and a validation span (< :data:`MIN_DURATION`).
    """

    def __init__(self, rec, params, fit_fraction: float = 0.6, log=None):
        self.measured = rec
        self.rec, self.spikes = despike_recording(rec, params)
        self.nominal = params
        self.base_mass = params["mass"]
        self.log = log or (lambda msg: print(msg, file=sys.stderr))
        self.model = BalanceModel(self.rec, params["stroke"], fit_fraction, spikes=self.spikes)
        m = self.model
        if len(m.spans["fit"].windows) < 2 or len(m.spans["val"].windows) < 2:
            raise ValueError(f"recording is {rec.duration:.2f} s: too short for fit and validation "
                             f"(needs at least {MIN_DURATION:g} s)")
        self.cal = None
        self.cal_values, self.cal_ci = {}, {}
        self.evaluations = 0
        self._projections = {}
        self._base_fit_res = None
        self._base = None  # (params, art, components) candidates are added to; None: the calibrated baseline

    def estimate_noise(self) -> dict:
        """Each channel's noise model from the fit span's residual of the calibrated model
        (:func:`.noise.estimate_noise`); set on the balance model and returned."""
        params, art = self.cal
        res = self.model.residuals(params, art, "fit")
        self.model.set_noise({c: estimate_noise(r) for c, r in res.items()})
        self._projections = {}
        return dict(self.model.noise)

    def sensor_artefacts(self) -> dict:
        """``report.json["sensor_artefacts"]``: the noise model per channel and the spikes found."""
        t = self.measured.t
        return {"noise": {c: n.to_json() for c, n in self.noise.items()},
                "spikes": {c: {"count": int(len(i)), "t_s": [float(t[k]) for k in i]} for c, i in self.spikes.items()}}

    @property
    def noise(self) -> dict:
        """Per-channel :class:`~.noise.ChannelNoise` the held-out statistics use."""
        return self.model.noise

    # -- calibration ------------------------------------------------------------
    def calibration_params(self, subsystems) -> list:
        """The calibration :class:`~.fitting.Param` of the balances ``subsystems``."""
        out = []
        for name, sub, unit in CALIBRATION:
            if sub in subsystems:
                v = self.nominal[name]
                out.append(Param(name, f"plant:{name}", unit, v / CALIBRATION_RANGE, v * CALIBRATION_RANGE, 1.0,
                                 log=True, prior=(v, CALIBRATION_PRIOR)))
        return out

    def calibrate(self, params=None, iterations: int | None = None):
        """Recalibrated baseline: hydraulic and force parameters fitted on the fit span, each balance on
        its own (they share no calibration parameter).

        Parameters
        ----------
        params : PlantParameters, optional
            Start values (default: the nominal model).
        iterations : int, optional
            Levenberg-Marquardt Jacobians per balance (default :data:`CALIBRATION_ITERATIONS`).

        Returns
        -------
        PlantParameters
            The recalibrated model (also kept as ``self.cal`` with the neutral sensor artefacts).
        """
        params = params or self.nominal
        art = SensorArtefacts()
        vals, ci = {}, {}
        for sub in ("hydraulic", "force"):
            r = fit(self.model, params, art, self.calibration_params((sub,)), (sub,),
                    max_iter=iterations or CALIBRATION_ITERATIONS)
            self.evaluations += r.nfev
            params = r.params
            vals.update(r.values)
            ci.update(r.ci95)
        self.cal_values, self.cal_ci = vals, ci
        self.cal = (params, art)
        self._base = None
        self._projections = {}
        self._base_fit_res = self.model.residuals(params, art, "fit")
        return params

    def second_fold(self) -> "Evaluator":
        """The other fold of a two-fold held-out evaluation: the same recording, noise models and
        nominal model, fitted on the validation span and judged on the fit span, calibrated there
        (from this fold's calibration)."""
        import copy

        other = copy.copy(self)
        other.model = self.model.swapped()
        other._projections = {}
        other._base = None
        other.calibrate(self.cal[0])
        return other

    @property
    def base(self) -> tuple:
        """(params, art) of the model candidates are fitted on top of: the calibrated baseline, or
        the model set by :meth:`adding_to`."""
        return self.cal if self._base is None else self._base[:2]

    @property
    def base_components(self) -> list:
        """The (Effect, Variant) pairs already in the model candidates are added to."""
        return [] if self._base is None else list(self._base[2])

    @contextmanager
    def adding_to(self, candidate):
        """Fit and guess candidates on top of ``candidate``'s model (forward selection): the effect
        modules' guesses see its residual, the fits free its effects' parameters jointly."""
        saved = (self._base, self._base_fit_res)
        r = candidate.fit_result
        self._base = (r.params, r.art, list(candidate.components))
        self._base_fit_res = self.model.residuals(r.params, r.art, "fit")
        try:
            yield self
        finally:
            self._base, self._base_fit_res = saved

    def calibration_report(self) -> dict:
        """``report.json["calibration"]``: nominal, fitted, 95 % interval and unit per parameter."""
        out = {}
        for p, v in self.cal_values.items():
            lo, hi = self.cal_ci.get(p, (float("nan"), float("nan")))
            out[p.name] = {"nominal": float(self.nominal[p.name]), "fitted": float(v), "ci95": [float(lo), float(hi)],
                           "unit": p.unit}
        return out

    # -- helpers the effect modules' guesses use --------------------------------------
    def fit_residual(self, channel: str) -> np.ndarray:
        """The recalibrated baseline's residual of ``channel`` on the fit span (channel unit)."""
        return self._base_fit_res[channel]

    def force_residual_and_position(self):
        """(baseline force residual [N], piston position [m]) on the fit span."""
        sp = self.model.spans["fit"]
        return self._base_fit_res["force"], self.model.x_p[sp.start:sp.stop]

    def positions_moved(self) -> np.ndarray:
        """Positions [m] (fit span, outside bursts) where the piston moved faster than 1 mm/s."""
        sp = self.model.spans["fit"]
        kin = self.model.kinematics(SensorArtefacts())
        x, v = kin.xs[sp.start:sp.stop], kin.v[sp.start:sp.stop]
        ok = ~self.model.bad[sp.start:sp.stop] & (np.abs(v) > 1e-3)
        return x[ok] if ok.sum() > 100 else x

    def linear_fit(self, subsystem: str, perturbations) -> tuple:
        """Linearised fit-span least squares of the baseline residual of one balance.

        Parameters
        ----------
        subsystem : str
            ``valve``, ``hydraulic`` or ``force``.
        perturbations : list of dict
            Each a ``{target: value}`` change applied to the baseline (targets as in
            :class:`~.fitting.Param`); its residual change is one regression column, with the
            calibration directions projected out.

        Returns
        -------
        (float, ndarray)
            The gain in whitened sum of squares and the coefficient of each perturbation (1 = the
            perturbation as given).
        """
        params, art = self.base
        subs = (subsystem,)
        proj = self.projection(subs)
        base = residual_vector(self.model, {c: self._base_fit_res[c] for c in channels_of(subs)}, art, params)
        cols = []
        for targets in perturbations:
            p1, a1 = apply_values(params, art, {free_parameter(k): v for k, v in targets.items()}, self.base_mass)
            r1 = residual_vector(self.model, self.model.residuals(p1, a1, "fit", subs), a1, p1)
            cols.append(proj.project(r1 - base))
            self.evaluations += 1
        X = np.stack(cols, axis=1)
        y = proj.project(base)
        coef, *_ = np.linalg.lstsq(X, -y, rcond=None)
        gain = float(y @ y - np.sum((y + X @ coef) ** 2))
        return gain, coef

    def linear_gain(self, channel, targets: dict, linear: str):
        """(gain, value) of one parameter ``linear`` (set in ``targets`` to a trial value) fitted
        linearly on the baseline (:meth:`linear_fit` of the force balance if ``channel`` is ``force``,
        else of the hydraulic balance)."""
        gain, coef = self.linear_fit("force" if channel == "force" else "hydraulic", [targets])
        return gain, float(coef[0]) * targets[linear]

    def supply_sensitivity(self, span: str):
        """How a supply-pressure change shows in the chambers on ``span``'s hydraulic windows.

        Returns
        -------
        (ndarray, dict)
            The sample index of the windows (windows x samples) and, per pressure channel, ``k``
            [1/s]: the chamber's pressure rate per pascal of supply change on the recalibrated model,
            ``beta/V Cv |x_v| / (2 sqrt(Ps - p))`` for the chamber the spool connects to supply, 0
            for the other.
        """
        m = self.model
        params, _ = self.base
        idx = m.window_index(m.spans[span].windows)
        x, xv = m.x_p[idx], m.x_v[idx]
        ps = params["supply_pressure"]
        v1 = params["dead_volume_1"] + params.area_1 * x
        v2 = params["dead_volume_2"] + params.area_2 * (params["stroke"] - x)
        k = {"p1": params["beta"] / v1 * params["Cv"] * np.maximum(xv, 0)
             / (2 * np.sqrt(np.maximum(ps - m.p["p1"][idx], 1e4))),
             "p2": -params["beta"] / v2 * params["Cv"] * np.minimum(xv, 0)
             / (2 * np.sqrt(np.maximum(ps - m.p["p2"][idx], 1e4)))}
        return idx, k

    # -- candidates ---------------------------------------------------------------------
    def projection(self, subsystems) -> CalibrationProjection:
        """The calibration projection of a set of balances (computed once per set and calibration)."""
        subs = tuple(sorted(subsystems))
        key = (subs, id(self._base[0]) if self._base is not None else None)
        if key not in self._projections:
            params, art = self.base
            self._projections[key] = CalibrationProjection(self.model, params, art, self.calibration_params(subs), subs,
                                                           self.base_mass)
            self.evaluations += self._projections[key].evaluations
        return self._projections[key]

    def fit_candidate(self, effect, variant, polish: bool = False, start=None, refine: bool = True):
        """Fit one form of an effect on the fit span, on top of :attr:`base` (the calibrated baseline
        or, in forward selection, the model :meth:`adding_to` set).

        Parameters
        ----------
        effect : Effect
            The catalogue effect (:mod:`.effects`).
        variant : Variant
            Its form.
        polish : bool
            False: the calibration of its balances profiled out linearly, from the grid or the
            effect's guess; True: fitted jointly with the calibration (and the base model's effects)
            from ``start``.
        start : FitResult, optional
            The start of a polish (a previous fit of the same form).
        refine : bool
            After the profiled fit, a short joint refinement with the calibration (and the base
            model's effects); False: the profiled fit only (screening).

        Returns
        -------
        FitResult
            The fitted form with the calibration of its balances.
        """
        params, art = self.base
        if variant.fixed:
            params, art = apply_values(params, art, {free_parameter(t): v for t, v in variant.fixed}, self.base_mass)
        prev = self.base_components
        subs = union_subsystems([e for e, _ in prev] + [effect], fit=True)
        cal_free = self.calibration_params(subs)
        prev_free = [p for _, v in prev for p in v.params]
        joint = cal_free + prev_free + list(variant.params)
        if polish:
            vals = [start.values.get(p) for p in cal_free + prev_free] + [start.values[p] for p in variant.params]
            r = fit(self.model, params, art, joint, subs, start=vals, max_iter=POLISH_ITERATIONS,
                    base_mass=self.base_mass)
            self.evaluations += r.nfev
            return self.recalibrate_rest([e for e, _ in prev] + [effect], r)
        seeds = effect.guess(self, variant) if effect.guess is not None else None
        if seeds is None:  # the main parameter's grid, the others from where the model has them
            rest = tuple(current_value(params, art, p, self.base_mass) for p in variant.params[1:])
            main = variant.params[0]
            seeds = [(g, *rest) for g in main.grid] or [(current_value(params, art, main, self.base_mass), *rest)]
        proj = self.projection(subs)
        if len(seeds) > SEEDS_REFINED:
            costs = []
            for s in seeds:
                vals = {p: min(max(v, p.low), p.high) for p, v in zip(variant.params, s)}
                try:
                    pp, aa = apply_values(params, art, vals, self.base_mass)
                    r = proj.project(residual_vector(self.model, self.model.residuals(pp, aa, "fit", subs), aa, pp))
                    costs.append(float(np.sum(np.sqrt(1 + (r / LOSS_SCALE) ** 2))))
                except Exception:  # noqa: BLE001 - an invalid start (parameter validation): skip it
                    costs.append(np.inf)
                self.evaluations += 1
            order = np.argsort(costs)
            seeds = [seeds[i] for i in order[:SEEDS_REFINED]]
        best = None
        for s in seeds:
            r = fit_profiled(self.model, params, art, variant.params, subs, proj, s, self.base_mass,
                             max_iter=PROFILED_ITERATIONS)
            self.evaluations += r.nfev
            if best is None or r.cost < best.cost:
                best = r
        if not refine:
            return best
        # joint refinement with the calibration (the linearised calibration is crude when a parameter
        # must move far, e.g. beta beside entrained air)
        # the calibration as the profiled fit left the model (a coupled effect parameter moved it there)
        vals = ([current_value(best.params, best.art, p, self.base_mass) for p in cal_free + prev_free]
                + [best.values[p] for p in variant.params])
        r = fit(self.model, params, art, joint, subs, start=vals, max_iter=FIT_ITERATIONS, base_mass=self.base_mass)
        self.evaluations += r.nfev
        return self.recalibrate_rest([e for e, _ in prev] + [effect], r)

    def recalibrate_rest(self, effects, r):
        """The calibration of the balances the effects show in but are not fitted on, re-fitted there
        with the effects as fitted (a sensor lag fitted on the hydraulics changes the kinematics the
        force balance was calibrated with)."""
        fitted = union_subsystems(effects, fit=True)
        rest = [s for s in union_subsystems(effects) if s not in fitted and s in ("hydraulic", "force")]
        if not rest:
            return r
        r2 = fit(self.model, r.params, r.art, self.calibration_params(rest), tuple(rest), max_iter=FIT_ITERATIONS,
                 base_mass=self.base_mass)
        self.evaluations += r2.nfev
        r.params = r2.params
        r.values.update(r2.values)
        return r

    # -- held-out -------------------------------------------------------------------------
    def heldout(self, params, art, subsystems=SUBSYSTEMS, base=None) -> dict:
        """Validation-span residuals and per-channel statistics of a model.

        Parameters
        ----------
        params, art : PlantParameters, SensorArtefacts
            The model.
        subsystems : tuple of str
            Balances evaluated; the channels of the others are copied from ``base``.
        base : dict, optional
            A previous :meth:`heldout` result.

        Returns
        -------
        dict
            ``res`` (per-channel residual, channel unit), ``stats`` (per-channel
            :func:`~.statistics.channel_statistics`, against the estimated noise) and ``chi2`` (the
            whitened chi-square sum over the channels).
        """
        m = self.model
        res = dict(base["res"]) if base else {}
        res.update(m.residuals(params, art, "val", subsystems))
        sp = m.spans["val"]
        u = m.u[sp.start:sp.stop]
        uw = m.u[m.window_index(sp.windows)]
        touched = set(channels_of(subsystems))
        stats = {}
        for c in CHANNELS:
            if base and c not in touched:
                stats[c] = base["stats"][c]
                continue
            stats[c] = self.channel_statistics(c, res[c], uw if c in ("p1", "p2") else u)
        return {"res": res, "stats": stats, "chi2": float(sum(s["chi2"] for s in stats.values()))}

    def channel_statistics(self, channel: str, r, u=None) -> dict:
        """:func:`~.statistics.channel_statistics` of one channel's residual against its estimated
        noise: the chi-square sum of the whitened residual, the block ratio against the noise model's
        block-mean level."""
        nz = self.noise[channel]
        st = channel_statistics(r, nz.level, u, block_sigma=nz.block_sigma(BLOCK))
        w = nz.innovations(r)
        w = w[np.isfinite(w)]
        st["chi2"] = float(np.sum(w * w))
        return st

    def structure(self, params, art, subsystems=("hydraulic", "force"), base=None) -> dict:
        """What the model's *form* leaves on the validation span: the calibration parameters of
        ``subsystems`` re-fitted there (the effect's own parameters stay as fitted on the fit span),
        then :meth:`heldout`. A calibration extrapolated from the fit span (a viscous coefficient
        fitted at low speed, validated at high speed) leaves slow structure that is a
        recalibration, not missing physics; this separates the two. Channels of other balances are
        copied from ``base`` (a previous ``structure`` result)."""
        m = self.model
        pp = params
        for sub in ("hydraulic", "force"):
            if sub in subsystems:
                r = fit(m, pp, art, self.calibration_params((sub,)), (sub,), span="val", max_iter=STRUCTURE_ITERATIONS,
                        base_mass=self.base_mass)
                self.evaluations += r.nfev
                pp = r.params
        subs = tuple(s for s in SUBSYSTEMS if s in subsystems or base is None)
        return self.heldout(pp, art, subs, base)

    # -- figures of a held-out evaluation -------------------------------------------------
    def nrmse(self, res: dict, params, span: str = "val") -> dict:
        """rms(residual) / std(measured) per channel on ``span`` (design-page NRMSE; for the force
        balance the std of the driving force ``A1 p1 - A2 p2 - m x''`` outside bursts)."""
        model = self.model
        sp = model.spans[span]
        sl = slice(sp.start, sp.stop)
        meas = {"x_v": model.x_v[sl], "p1": model.p["p1"][sl], "p2": model.p["p2"][sl]}
        out = {}
        for c in CHANNELS:
            r = np.asarray(res[c]).ravel()
            r = r[np.isfinite(r)]
            if c == "force":
                kin = model.kinematics(SensorArtefacts())
                f = (model.p["p1"][sl] * params.area_1 - model.p["p2"][sl] * params.area_2
                     - params["mass"] * kin.a[sl])
                s = float(np.std(f[~model.bad[sl]]))
            else:
                s = float(np.std(meas[c]))
            out[c] = float(np.sqrt(np.mean(r ** 2)) / s) if s > 0 and r.size else float("nan")
        return out

    def effect_size(self, ho: dict, base: dict, periodic: bool = False) -> float:
        """How far a held-out prediction ``ho`` departs from the baseline's, in what a 50-sample
        (``BLOCK``) average of the channel's sensor resolves: the largest channel rms of the block means
        of the residual difference over ``level / sqrt(BLOCK)``, the block-mean scatter of a white
        sensor of the channel's noise level. Below 1 an effect changes nothing a physical reading of
        the channel could tell, however significant its fit (a 0.02 % sensor gain can be significant).
        The floor is the sensor's level, not its correlation: that the change is not the noise's slow
        wander is what the whitened held-out gain and its agreement between the two folds establish.

        ``periodic`` (a line, e.g. a pump ripple): block means average a line away (sinc(f BLOCK dt):
        0.64 at 10 Hz, 0 at 20 Hz), so the line's own amplitude, sqrt(2) times the difference's rms per
        sample, is compared with the same floor: a line moves the prediction by its amplitude at its
        crests, as a slow change moves it by its block mean."""
        out = 0.0
        for ch in CHANNELS:
            d = np.asarray(ho["res"][ch]) - np.asarray(base["res"][ch])
            d, crest = (d[np.isfinite(d)], np.sqrt(2.0)) if periodic else (block_means(d, BLOCK), 1.0)
            if d.size:
                floor = self.noise[ch].level / np.sqrt(BLOCK)
                out = max(out, float(crest * np.sqrt(np.mean(d ** 2)) / floor))
        return out

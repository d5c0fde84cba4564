"""Friction map and LuGre parameters from open-loop valve steps (thesis 5.2.2, 5.3, chapter V).

One experiment for the whole friction model, made for a rig that creeps and
stick-slips (the thesis' own: with sigma0 = 4e4 N/m the bristles must deflect
``(alpha0 + alpha1)/sigma0`` ~ 7 mm before sliding starts):

1. velocity per sample by the ICI rule (:mod:`.kinematics`);
2. every constant-command window split into labelled segments, each with its
   reason (:mod:`.friction_segments`): ``steady`` sliding only after
   3 pre-sliding distances of travel, with stationary velocity and
   friction and no periodic motion in the position; ``pre-sliding`` creep;
   ``stick-slip``; ``transient``; ``oscillating`` (a limit cycle faster than
   the velocity estimate resolves: in neither fit, its mean friction is not
   the map's and the momentum model cannot follow the unresolved velocity);
   ``at rest``; ``end stop``;
3. the steady blocks pin ``alpha0`` and ``alpha2`` (eq. 5.12), the integrated
   momentum balance over the pre-sliding, stick-slip and transient segments
   gives ``alpha1, v_s, sigma0, sigma1`` (eq. 3.30 with eq. 5.5-5.7, nonlinear
   least squares, :mod:`.lugre_fit`); the classification is redone with the
   identified bristle scales until the settling travel no longer changes;
4. 95 % intervals for every parameter (jackknife over recordings, plus the
   analysis-choice spread and the static noise, see :mod:`.lugre_fit`);
5. a parameter whose 95 % interval spans more than a factor
   ``UNIDENTIFIED_SPREAD`` (upper/lower), or whose fit runs to a search bound,
   is reported ``unidentified`` with the reason and the experiment that would
   determine it, never as a number. Values and intervals all come from the
   one fit with all six free, so a parameter that is only determined given an
   undetermined one is itself unidentified (marginal, not conditional, intervals).
"""
from __future__ import annotations

import os

import numpy as np

from .common import IdentificationError, IdentResult, Progress, constant_runs
from .friction_segments import (DYNAMIC_LABELS, FRICTION_GAP_N, LABELS, PRESLIDING_MULTIPLE, BristleScales,
                                classify_recording, recording_signals, speed_text)
from .kinematics import adaptive_velocity
from .lugre_fit import (I_A0, I_A1, I_A2, I_S0, I_S1, I_VS, LOWER, MISFIT_LIMIT, NAMES, UNITS, UPPER, WINDOW_S,
                        FrictionProblem, SteadyBlocks, momentum_windows)

#: a parameter whose 95 % interval spans more than this factor (upper/lower) is unidentified
UNIDENTIFIED_SPREAD = 3.0
Z95 = 1.959964
#: analysis variants (momentum-window length [s], velocity polynomial order) whose spread enters the intervals
ANALYSIS_VARIANTS = ((0.01, 2), (0.04, 2), (0.02, 3))
#: the classification is redone until the settling travel (at these velocities [m/s]) changes by less than this
D_PS_TOLERANCE = 0.1
SCALE_CHECK_VELOCITIES = (1e-3, 3e-3, 1e-2, 3e-2)
MAX_PASSES = 3
#: shortest constant-command window considered [s]
MIN_WINDOW_S = 0.05

WHAT = {"alpha0": "Coulomb friction, eq. 5.6", "alpha1": "Stribeck friction, eq. 5.6",
        "alpha2": "viscous coefficient, eq. 5.7", "v_s": "Stribeck velocity, eq. 5.6",
        "sigma0": "bristle stiffness, eq. 5.7", "sigma1": "bristle damping, eq. 5.7"}
LABEL_COLOURS = {"steady": "tab:green", "transient": "tab:orange", "pre-sliding": "tab:blue",
                 "stick-slip": "tab:red", "oscillating": "tab:purple", "at rest": "0.8", "end stop": "k"}


def stribeck(v, alpha0, alpha1, alpha2, v_s):
    """eq. 5.12: (alpha0 + alpha1 exp(-(v/v_s)^2)) sgn(v) + alpha2 v [N]

    Parameters
    ----------
    v : array_like
        Velocity [m/s].
    alpha0, alpha1 : float
        Coulomb and Stribeck levels [N].
    alpha2 : float
        Viscous coefficient [N s/m].
    v_s : float
        Stribeck velocity [m/s].

    Returns
    -------
    numpy.ndarray
        Friction [N].
    """
    return (alpha0 + alpha1 * np.exp(-(v / v_s) ** 2)) * np.sign(v) + alpha2 * v


def _experiment_text(name, d_ps):
    travel = f"{PRESLIDING_MULTIPLE:g} (alpha0+alpha1)/sigma0 = {PRESLIDING_MULTIPLE * d_ps * 1e3:.2g} mm"
    if name in ("alpha0", "alpha2"):
        return (f"valve steps of 5-10 V (or a staircase of them) held until the piston has slid more than {travel} "
                "at a constant velocity, at two or more valve openings (thesis 5.2.2)")
    if name in ("alpha1", "v_s"):
        return ("valve steps from rest below and through the stick-slip range (here about 0.2-3 V): creep and "
                "stick-slip sample the Stribeck drop (thesis 5.2.2); or slow valve ramps from rest (5.2.1)")
    return ("slow valve ramps from rest or small valve steps (about 0.2-1 V) whose creep stays in pre-sliding "
            "(thesis 5.3), plus steps that stick-slip")


class _Pass:
    """One classification + fit of all recordings."""

    def __init__(self, sigs, segments, windows, blocks, problem, sol, d_ps):
        self.sigs, self.segments, self.windows, self.blocks = sigs, segments, windows, blocks
        self.problem, self.sol, self.d_ps = problem, sol, d_ps
        self.theta = problem.theta(sol.x)


def _static_pins(blocks: SteadyBlocks, a1, vs) -> bool:
    """Do the steady blocks alone determine alpha0 and alpha2 (95 % half-width within 50 %)?"""
    if blocks.n < 2 or np.ptp(np.abs(blocks.velocity)) <= 0.05 * np.max(np.abs(blocks.velocity)):
        return False
    coef, cov, _ = blocks.linear_fit(a1, vs)
    se = np.sqrt(np.diag(cov))
    return bool(np.all(coef > 0) and np.all(Z95 * se <= 0.5 * coef))


def _build_problem(sigs, segments, d_ps, start, free, window_s=WINDOW_S):
    windows = [momentum_windows(s, segs, window_s, d_ps) for s, segs in zip(sigs, segments)]
    blocks = SteadyBlocks.from_segments(segments)
    n_windows = sum(w.n_used for w in windows if w is not None)
    profile = n_windows > 0 and _static_pins(blocks, start[I_A1], start[I_VS])
    if profile:
        free = [i for i in free if i not in (I_A0, I_A2)]
    return windows, blocks, FrictionProblem(windows, blocks, free, start, profile)


def _scales(th) -> BristleScales:
    return BristleScales(th[I_A0], th[I_A1], th[I_VS], th[I_S0])


def _one_pass(sigs, start_theta, free, scales: BristleScales, progress, starts=1):
    d_ps = scales.presliding_distance
    segments = [classify_recording(s, scales, MIN_WINDOW_S) for s in sigs]
    windows, blocks, problem = _build_problem(sigs, segments, d_ps, start_theta, free)
    n_windows = sum(w.n_used for w in windows if w is not None)
    if n_windows + (blocks.n if not problem.profile_static else 0) <= len(problem.free):
        raise IdentificationError(
            f"too little motion for the friction fit in {len(sigs)} recording(s): {n_windows} usable momentum "
            f"window(s) of {WINDOW_S * 1e3:g} ms and {blocks.n} steady block(s); friction-map needs valve steps "
            "that move the piston")
    th0 = np.asarray(start_theta, float)
    cands = [th0]
    if starts > 1:
        for fvs, fs1 in ((2.0, 0.3), (0.5, 3.0))[:starts - 1]:
            t = th0.copy()
            t[I_VS] *= fvs
            t[I_S1] *= fs1
            cands.append(t)
    sol = problem.best_of(cands, progress)
    problem.rescale(sol.x)
    sol = problem.solve(sol.x)
    return _Pass(sigs, segments, windows, blocks, problem, sol, d_ps)


def _uncertainty(p: _Pass, sigs_by_order, progress):
    """Std of log(parameter) per parameter and of log(alpha0+alpha1): jackknife, analysis spread, static noise."""
    prob = p.problem
    th = p.theta
    q = p.sol.x

    def funcs(t):
        t = np.asarray(t, float)
        return np.concatenate([np.log(t), [np.log(t[I_A0] + t[I_A1])]])

    f_hat = funcs(th)
    comp = {}
    st = prob.static_propagation(q)
    st7 = np.concatenate([st, [np.hypot(th[I_A0] * st[I_A0], th[I_A1] * st[I_A1]) / (th[I_A0] + th[I_A1])]])
    # i.i.d. Jacobian errors: the floor (a parameter the residuals do not feel gets an infinite one), carried
    # through the profile too: alpha0, alpha2 solved from the steady blocks move with alpha1 and v_s, and the
    # jackknife cannot see that when few recordings carry the dynamic windows
    cov = prob.jacobian_cov(p.sol)
    grad = _log_gradient(prob, q, funcs)
    with np.errstate(invalid="ignore"):
        var = np.array([float(g @ np.where(np.outer(g, g) != 0, cov, 0.0) @ g) for g in grad])
    jac = np.where(np.isfinite(var), np.sqrt(np.clip(var, 0.0, None)), np.inf)
    if prob.profile_static:  # plus the blocks' own noise given alpha1, v_s
        for i in (I_A0, I_A2, 6):
            jac[i] = np.hypot(jac[i], st7[i])
    comp["jacobian"] = jac
    reps = prob.jackknife(q, progress)
    if reps is not None:
        F = np.array([funcs(r) for r in reps])
        G = F.shape[0]
        comp["jackknife"] = np.sqrt((G - 1) / G * np.sum((F - F.mean(axis=0)) ** 2, axis=0))
        method = f"jackknife over {G} recordings"
    else:
        comp["jackknife"] = jac.copy()
        method = "Jacobian at the optimum (i.i.d. windows; fewer than 3 recordings, no jackknife)"
    var_f = []
    for window_s, order in ANALYSIS_VARIANTS:
        sigs = sigs_by_order(order)
        windows = [momentum_windows(s, segs, window_s, p.d_ps) for s, segs in zip(sigs, p.segments)]
        for w, w0 in zip(windows, p.windows):
            if w is not None and w0 is not None:
                w.scale, w.left_out = w0.scale, w0.left_out
        vp = FrictionProblem(windows, p.blocks, prob.free, prob.fixed, prob.profile_static)
        sol = vp.solve(q, max_nfev=50)
        var_f.append(funcs(vp.theta(sol.x)))
        if progress:
            progress(f"analysis variant: window {window_s * 1e3:g} ms, velocity polynomial order {order}")
    comp["analysis"] = np.sqrt(np.mean((np.array(var_f) - f_hat) ** 2, axis=0))
    comp["static"] = st7
    total = np.maximum(np.sqrt(comp["jackknife"] ** 2 + comp["analysis"] ** 2 + comp["static"] ** 2),
                       comp["jacobian"])
    # parameters held fixed carry no information
    held = [i for i in range(6) if i not in prob.free and not (prob.profile_static and i in (I_A0, I_A2))]
    total[held] = np.inf
    return total, comp, method


def _log_gradient(prob, q, funcs, h: float = 1e-6) -> np.ndarray:
    """d funcs(theta(q)) / d q by forward differences (rows: the functions, columns: the free log-parameters);
    exact zeros where a function does not depend on a parameter."""
    f0 = funcs(prob.theta(q))
    cols = []
    for j in range(len(q)):
        qj = np.array(q, float)
        qj[j] += h
        cols.append((funcs(prob.theta(qj)) - f0) / h)
    return np.column_stack(cols) if cols else np.zeros((f0.size, 0))


def _jacobian_determined(p: _Pass, idx) -> bool:
    """Quick check (i.i.d. Jacobian errors, no jackknife) that the parameters ``idx`` are determined."""
    prob = p.problem
    cov = prob.jacobian_cov(p.sol)
    for i in idx:
        if _at_bound(p.theta, i):
            return False
        if i in prob.free:
            se = np.sqrt(cov[prob.free.index(i), prob.free.index(i)])
            if not np.exp(2 * Z95 * se) <= UNIDENTIFIED_SPREAD:
                return False
    return True


def _at_bound(th, i):
    return bool(np.log(th[i] / LOWER[i]) < 0.01 or np.log(UPPER[i] / th[i]) < 0.01)


def _coverage(segments, blocks):
    """Seconds per label and the steady velocities, for the reasons."""
    secs = {lab: 0.0 for lab in LABELS}
    for segs in segments:
        for s in segs:
            secs[s.label] += s.t_end - s.t_start
    levels = []
    for v in sorted(np.abs(blocks.velocity)):
        if not levels or v > 1.1 * levels[-1]:
            levels.append(v)
    return secs, levels


def _unidentified_reason(name, th, i, se, secs, levels):
    unit = UNITS[i]
    if _at_bound(th, i):
        stat = f"the fit runs to the search bound ({th[i]:.3g} {unit})"
    elif not np.isfinite(se):
        stat = "not determined"
    else:
        lo, hi = th[i] * np.exp(-Z95 * se), th[i] * np.exp(Z95 * se)
        stat = f"the recordings allow anything in {lo:.3g} .. {hi:.3g} {unit} (95 %)"
    ctx = ""
    dyn = secs["pre-sliding"] + secs["stick-slip"]
    if name in ("alpha0", "alpha2"):
        if not levels:
            ctx = "no steady sliding (no segment slid 3 pre-sliding distances at a stationary velocity)"
            if secs["oscillating"] > 0:
                ctx += f"; {secs['oscillating']:.3g} s oscillate in a limit cycle (not points of the static map)"
        elif len(levels) < 2:
            ctx = (f"steady sliding at one velocity only ({levels[0] * 1e3:.3g} mm/s): alpha0 and alpha2 v "
                   "cannot be told apart")
    elif name in ("alpha1", "v_s"):
        if dyn == 0:
            ctx = ("no creep or stick-slip in the recordings (only steady sliding and breakaway transients): "
                   "the Stribeck drop at low velocity is not sampled")
    elif dyn + secs["transient"] == 0:
        ctx = "no pre-sliding, breakaway or stick-slip: the bristle dynamics are not excited"
    return f"{ctx}; {stat}" if ctx else stat


def identify_friction_map(recordings, params, progress: Progress | None = None) -> IdentResult:
    """alpha0 .. sigma1 of the LuGre model (eq. 5.5-5.7) from open-loop valve-step recordings (module doc).

    Parameters
    ----------
    recordings : list of Recording
        Open-loop recordings with held valve commands (steps from rest).
    params : PlantParameters
        Base parameters: geometry and mass for the force balance, friction values as the fit's start.
    progress : Progress, optional
        Progress lines on stderr.

    Returns
    -------
    IdentResult
        ``alpha0 .. sigma1`` and ``stiction_N`` with 95 % intervals (or ``unidentified``), segment labels
        and reasons in ``details["segments"]``, ``plot(fig)`` of the map and the labels.
    """
    progress = progress or Progress("friction-map")
    if not recordings:
        raise IdentificationError("friction-map needs at least one recording")
    for r in recordings:
        if np.max(np.abs(r.u)) < 1e-6:
            raise IdentificationError(f"recording {r.source or '(in memory)'}: the valve command is zero "
                                      "throughout; friction-map needs valve steps")
    base = np.array([float(params[n]) for n in NAMES])
    cache = {}

    def sigs_by_order(order):
        if order not in cache:
            cache[order] = [recording_signals(r, params, adaptive_velocity(r.x_p, r.dt, polyorder=order))
                            for r in recordings]
        return cache[order]

    sigs = sigs_by_order(2)
    if not any(constant_runs(r.u, max(int(round(MIN_WINDOW_S / r.dt)), 3)) for r in recordings):
        raise IdentificationError(f"no constant valve-command windows of at least {MIN_WINDOW_S:g} s in "
                                  f"{len(recordings)} recording(s): friction-map needs held valve steps")
    all_free = list(range(6))
    scales = _scales(base)
    start = base.copy()
    p = None
    for k in range(MAX_PASSES):
        progress(f"pass {k + 1}: classification with pre-sliding distance {scales.presliding_distance * 1e3:.3g} mm")
        p = _one_pass(sigs, start, all_free, scales, progress, starts=3 if k == 0 else 1)
        if not _jacobian_determined(p, (I_A0, I_A1, I_VS, I_S0)):
            break  # the bristle scales are not measured: keep the base values
        start = p.theta.copy()
        new = _scales(p.theta)
        change = max(abs(new.settling_travel(v) / scales.settling_travel(v) - 1.0) for v in SCALE_CHECK_VELOCITIES)
        scales = new
        if change < D_PS_TOLERANCE:
            break
        p = None
    if p is None:  # the last pass changed the scales: classify once more with them
        p = _one_pass(sigs, start, all_free, scales, progress)
    se, comp, method = _uncertainty(p, sigs_by_order, progress)
    with np.errstate(over="ignore"):
        spread = np.exp(2 * Z95 * se)
    bad = {i for i in range(6) if not (spread[i] <= UNIDENTIFIED_SPREAD) or _at_bound(p.theta, i)}
    th = p.theta
    secs, levels = _coverage(p.segments, p.blocks)
    n_win = sum(w.n_used for w in p.windows if w is not None)
    out = IdentResult("friction-map")
    for i, name in enumerate(NAMES):
        if i in bad:
            out.add_unidentified(name, UNITS[i], _unidentified_reason(name, th, i, se[i], secs, levels),
                                 _experiment_text(name, p.d_ps))
            continue
        lo, hi = th[i] * np.exp(-Z95 * se[i]), th[i] * np.exp(Z95 * se[i])
        if i in (I_A0, I_A2) and (p.problem.profile_static or n_win == 0):
            how = "steady blocks, eq. 5.12"
        elif i in (I_A0, I_A2) and p.blocks.n:
            how = "steady blocks and momentum balance, fitted jointly"
        else:
            how = "momentum balance over pre-sliding, stick-slip and transient segments"
        out.add(name, th[i], th[i] * se[i], UNITS[i], f"{WHAT[name]}; {how}", update=True, interval=(lo, hi))
    # the breakaway level alpha0 + alpha1 can be determined even when its parts are not
    st = th[I_A0] + th[I_A1]
    if spread[6] <= UNIDENTIFIED_SPREAD and not (_at_bound(th, I_A0) or _at_bound(th, I_A1)):
        out.add("stiction_N", st, st * se[6], "N", "breakaway force alpha0 + alpha1",
                interval=(st * np.exp(-Z95 * se[6]), st * np.exp(Z95 * se[6])))
    else:
        out.add_unidentified("stiction_N", "N", "alpha0 + alpha1 is not determined: " + _unidentified_reason(
            "alpha1", th, I_A1, se[I_A1], secs, levels), _experiment_text("alpha1", p.d_ps))
    _notes(out, recordings, p, secs, levels, method, bad)
    seg_rows = [s.to_dict() for segs in p.segments for s in segs]
    out.details = {
        "segments": seg_rows,
        "segment_counts": {lab: sum(1 for s in seg_rows if s["label"] == lab) for lab in LABELS},
        "presliding_distance_m": p.d_ps,
        "steady_blocks": int(p.blocks.n),
        "momentum_windows": int(sum(w.n_used for w in p.windows if w is not None)),
        "alpha0_alpha2_from_steady_blocks": bool(p.problem.profile_static),
        "interval_method": method + "; + spread over analysis variants (window 10/40 ms, local-cubic velocity); "
                           "+ steady-block noise (delta method); 95 % = exp(+-1.96 s) on the log scale",
        "log_std_components": {k: {NAMES[i] if i < 6 else "stiction_N": float(v[i]) for i in range(7)}
                               for k, v in comp.items()},
    }
    out.plot = _plotter(p, out)
    out.figsize = (14.0, 6.0 + 0.22 * len(recordings))
    return out


def _notes(out, recordings, p, secs, levels, method, bad):
    counts = {lab: sum(1 for segs in p.segments for s in segs if s.label == lab) for lab in LABELS}
    out.notes.append(f"{len(recordings)} recording(s): " + ", ".join(f"{counts[lab]} {lab}" for lab in LABELS
                                                                     if counts[lab]) + " segment(s)")
    nw = sum(w.n_used for w in p.windows if w is not None)
    if p.blocks.n:
        if p.problem.profile_static:
            how = " pin alpha0 and alpha2 (eq. 5.12, linear given alpha1, v_s)"
        elif nw == 0:
            how = " are all the data (no pre-sliding, stick-slip or transient windows)"
        else:
            how = " do not pin alpha0 and alpha2 alone: all six fitted jointly with the momentum windows"
        out.notes.append(f"{p.blocks.n} steady blocks of 0.5 s at |v| " + ", ".join(f"{v * 1e3:.3g}" for v in levels)
                         + " mm/s" + how)
    rms = float(np.sqrt(np.mean(p.sol.fun ** 2))) if p.sol.fun.size else float("nan")
    out.notes.append(f"{nw} momentum windows of {WINDOW_S * 1e3:g} ms over {secs['pre-sliding']:.3g} s pre-sliding, "
                     f"{secs['stick-slip']:.3g} s stick-slip and {secs['transient']:.3g} s transient segments; "
                     f"residual rms {rms:.3g} noise stds")
    out_w = [w for w in p.windows if w is not None and w.left_out]
    if out_w:
        out.notes.append(f"{len(out_w)} recording(s) left out of the dynamic fit (steady blocks kept): the LuGre "
                         f"momentum model misses their median window by more than {MISFIT_LIMIT:g} noise stds ("
                         + ", ".join(f"{os.path.basename(w.source) or 'recording'} {w.scale:.3g}" for w in out_w)
                         + "): slips or breakaways faster than the samples resolve")
    if secs["oscillating"] > 0:
        out.notes.append(f"{secs['oscillating']:.3g} s oscillating (limit cycle: periodic motion in the position that "
                         "the velocity estimate averages out) left out of both fits")
    out.notes.append(f"classification with pre-sliding distance (alpha0+alpha1)/sigma0 = {p.d_ps * 1e3:.3g} mm "
                     f"(steady only after {PRESLIDING_MULTIPLE:g} x that and a bristle transient < "
                     f"{FRICTION_GAP_N:g} N)")
    out.notes.append(f"95 % intervals: {method}, plus analysis-choice spread and steady-block noise")
    if bad:
        out.notes.append("unidentified: " + ", ".join(NAMES[i] for i in sorted(bad)) + " (95 % interval wider than "
                         f"a factor {UNIDENTIFIED_SPREAD:g}, or at a search bound); the other values and intervals are "
                         "those of the same fit, all six free")
    th = p.theta
    lim = th[I_A2] * th[I_A0] / th[I_A1]
    if secs["stick-slip"] > 0 and not ({I_A0, I_A1, I_A2, I_S1} & bad):
        out.notes.append(f"sigma1 {th[I_S1]:.3g} > alpha2 alpha0/alpha1 = {lim:.3g} N s/m: not passive "
                         "(Astrom and Canudas de Wit 2008), consistent with the stick-slip seen"
                         if th[I_S1] > lim else
                         f"sigma1 {th[I_S1]:.3g} <= alpha2 alpha0/alpha1 = {lim:.3g} N s/m (passive)")


def _plotter(p: _Pass, out: IdentResult):
    def plot(fig):
        from matplotlib.patches import Patch

        th = p.theta
        n_rec = len(p.segments)
        gs = fig.add_gridspec(2, 2, height_ratios=[1.0, max(1.2, 0.16 * n_rec)], width_ratios=[1.0, 1.0])
        ax = fig.add_subplot(gs[0, 0])
        ax2 = fig.add_subplot(gs[0, 1])
        axt = fig.add_subplot(gs[1, :])
        # (a) the map: steady blocks, window means of the dynamic segments, the identified eq. 5.12
        for lab in DYNAMIC_LABELS:
            vs, fs = [], []
            for sig, segs, w in zip(p.sigs, p.segments, p.windows):
                if w is None or w.left_out:
                    continue
                lab_mask = np.zeros(sig.t.size, bool)
                for s in segs:
                    if s.label == lab:
                        lab_mask[s.i0:s.i1 + 1] = True
                b = w.bounds
                use = w.use & lab_mask[b[:-1]]
                T = np.diff(b) * w.dt
                vs.append(((w.x_int[b[1:]] - w.x_int[b[:-1]]) / T)[use])
                fs.append((w.measured / T)[use])
            if vs:
                v = np.concatenate(vs)
                f = np.concatenate(fs)
                ax.plot(v * 1e3, f, ".", ms=1.5, alpha=0.3, color=LABEL_COLOURS[lab],
                        label=f"{lab} (20 ms window means, dynamic fit)")
        if p.blocks.n:
            ax.errorbar(p.blocks.velocity * 1e3, p.blocks.friction, yerr=p.blocks.se, fmt="o", ms=4,
                        color=LABEL_COLOURS["steady"], mec="k", label="steady blocks (eq. 5.4)")
        vmax = 60e-3
        vg = np.concatenate([-np.geomspace(vmax, 1e-5, 300), np.geomspace(1e-5, vmax, 300)])
        if all(out.estimates[n].identified for n in ("alpha0", "alpha1", "alpha2", "v_s")):
            ax.plot(vg * 1e3, stribeck(vg, th[I_A0], th[I_A1], th[I_A2], th[I_VS]), "k-", lw=1.2,
                    label="identified eq. 5.12")
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_xlim(-vmax * 1e3, vmax * 1e3)
        lim = 1.6 * (th[I_A0] + th[I_A1])
        ax.set_ylim(-lim, lim)
        ax.set_xlabel("piston velocity, mm/s (symlog)")
        ax.set_ylabel("friction, N")
        ax.legend(fontsize=6, loc="lower right")
        ax.set_title("friction map: " + ", ".join(
            f"{n} {out.estimates[n].value:.4g}" if out.estimates[n].identified else f"{n} unidentified"
            for n in ("alpha0", "alpha1", "alpha2", "v_s")), fontsize=8)
        # (b) measured vs model friction in a recording with a few large slips (else the most dynamic one)
        def score(g):
            if p.windows[g] is None or p.windows[g].left_out:
                return (-1, 0.0)
            ss = [s for s in p.segments[g] if s.label == "stick-slip"]
            few = any(2 <= s.n_slips <= 10 for s in ss)
            return (int(few), sum(s.t_end - s.t_start for s in p.segments[g] if s.label in DYNAMIC_LABELS))

        k_best = max(range(n_rec), key=score)
        w = p.windows[k_best]
        if w is not None:
            b = w.bounds
            T = np.diff(b) * w.dt
            tm = p.sigs[k_best].t[b[:-1]]
            ax2.plot(tm, w.measured / T, "k-", lw=0.6, label="measured (momentum balance)")
            ax2.plot(tm, w.model(th) / T, "r--", lw=0.8, label="LuGre, identified")
            ax2.set_ylim(-lim, lim)
            ax2.legend(fontsize=6)
        ax2.set_xlabel("t, s")
        ax2.set_ylabel("friction (20 ms means), N")
        ax2.set_title(f"{os.path.basename(p.sigs[k_best].source) or 'recording'}: sigma0 "
                      + (f"{th[I_S0]:.3g}" if out.estimates["sigma0"].identified else "unidentified") + ", sigma1 "
                      + (f"{th[I_S1]:.3g}" if out.estimates["sigma1"].identified else "unidentified"), fontsize=8)
        # (c) every segment's label and (brief) reason
        for row, (sig, segs) in enumerate(zip(p.sigs, p.segments)):
            y = n_rec - 1 - row
            t_end = sig.t[-1] if sig.t.size else 1.0
            texts = []
            for s in segs:
                axt.barh(y, s.t_end - s.t_start, left=s.t_start, height=0.7, color=LABEL_COLOURS[s.label],
                         edgecolor="none")
                if s.label not in ("at rest",):
                    texts.append(f"{s.label}: {_brief(s)}")
            axt.text(1.01 * t_end if t_end > 0 else 1.0, y, " | ".join(texts), fontsize=5, va="center")
        axt.set_yticks(range(n_rec))
        axt.set_yticklabels([f"{os.path.basename(s.source)[:24]} u={segs[-1].u if segs else 0:g} V"
                             for s, segs in zip(p.sigs[::-1], p.segments[::-1])], fontsize=5)
        axt.set_xlabel("t, s")
        handles = [Patch(color=c, label=lab) for lab, c in LABEL_COLOURS.items()]
        axt.legend(handles=handles, fontsize=6, loc="lower left", ncol=len(handles), bbox_to_anchor=(0.0, 1.0))
        axt.set_title("segments (label: reason)", fontsize=8, loc="right")
        axt.set_xlim(0, 2.6 * max((s.t[-1] for s in p.sigs), default=1.0))

    return plot


def _brief(s) -> str:
    """A short form of a segment's reason for the plot."""
    if s.label == "stick-slip":
        return f"{s.n_slips} slip(s), peak >= {speed_text(abs(s.peak_velocity))}"
    if s.label == "pre-sliding":
        return f"{s.travel * 1e3:.2g} mm < {PRESLIDING_MULTIPLE:g} d_ps"
    if s.label == "steady":
        return f"{len(s.blocks)} blocks, {s.velocity * 1e3:.3g} mm/s, {s.friction:.4g} N"
    if s.label == "oscillating":
        return f"limit cycle about {s.velocity * 1e3:.3g} mm/s"
    if s.label == "transient":
        return "breakaway" if s.reason.startswith("breakaway") else "not stationary"
    return s.label

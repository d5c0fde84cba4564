"""Accuracy sweeps over noise seeds (benchmarks behind the accuracy figures of docs/results/accuracy.md, issue 21).

    hydraulic-bench identify-sweep [--seeds N] [--shared-recordings DIR] --json
    hydraulic-bench demo-sweep [--seeds N] --json
    hydraulic-bench compensation-sweep [--seeds N] --json
    hydraulic-bench close-loop-sweep [--seeds N] [--sigma1 S|thesis] [--effects a,b] [--identification-eta E] --json

Each prints, per figure, the value of every seed, the range and the worst seed; the suite's tests
assert the same figures on a lighter set of seeds (docs/results/accuracy.md lists which test backs
which figure, and at what tolerance). Seeds are fixed ranges spaced so that no two seeds of a sweep
share a noise realisation (an experiment of ``k`` recordings seeds them ``seed .. seed + k - 1``).

- **identify-sweep**: valve FRF of the thesis' table A.1 (fixed data); bulk modulus and valve
  coefficient on the project's simulator with the true beta 20 % and Cv 10 % off the base
  parameters given to the tool, 16-bit ADCs, the simulator at 8 initial substeps per sample;
  the friction map on the thesis rig (22 valve steps, nominal friction 20-50 % off, 16-bit ADCs,
  4 substeps); the friction map of the shared friction-steps set (fixed data), whole and its
  steady sliding alone.
- **demo-sweep**: the demo's figures (step, sine, chattering, the thesis' eps, the robustness
  table) at the integrator's tolerances and 3x, 10x, 100x tighter, and the step and sine with
  sensor noise over seeds.
- **compensation-sweep**: each compensable effect hidden in the passive plant, the thesis step
  and sine in process with the controller's model without and with the effect
  (``test_control_compensation.py``); the null bias and the deadband also on the thesis plant,
  where the step's steady-state error is what a compensation shows.
- **close-loop-sweep**: the close-the-loop cycle's in-process twin (``run_close_the_loop_in_process``)
  for each effect and seed. It runs the diagnosis, so its figures move with the diagnosis code.
"""
from __future__ import annotations

import functools
import json
import math
import os
import shutil
import sys
import tempfile
import time

import numpy as np

from ..jsonio import to_jsonable
from .common import CliError

#: the friction map's parameters (README table) and the bulk-modulus experiment's
FRICTION_NAMES = ("alpha0", "alpha1", "alpha2", "v_s", "sigma0", "sigma1", "stiction_N")
FLUID_NAMES = ("beta", "Cv")
#: first seeds of the sweeps and their spacing (an experiment of k recordings uses seed .. seed + k - 1;
#: a close-the-loop cycle uses noise_seed, + 1, + 2 for its before, identification and after runs)
SEED_RANGES = {"friction": (500, 100), "fluid": (10, 10), "cycle": (1, 10)}  # first seed, spacing
COMPENSATION_SEED0 = 1
#: the bulk-modulus runs' true plant against the base parameters the tool gets (nominal off)
FLUID_TRUTH_SCALE = {"beta": 1.2, "Cv": 0.9}
FLUID_N_SUB = 8
FRICTION_N_SUB = 4
#: the shared set's fast steps (steady sliding at 14-23 mm/s after a breakaway); from 2 s on they
#: hold steady sliding only
FAST_STEPS = ("valve_step_09.csv.gz", "valve_step_10.csv.gz", "valve_step_20.csv.gz", "valve_step_21.csv.gz")
STEADY_FROM_S = 2.0
#: effects of the compensation study (issue 13), sizes of the shared recordings; payload is not one
#: (docs/results/diagnosis.md, Closing the loop: a heavier model raises the loop gain)
COMPENSATION_EFFECTS = (
    {"valve_null_bias": 0.12},
    {"deadband_width": 0.25},
    {"load_spring_stiffness": 4000.0, "load_spring_position": 0.07},
    {"asymmetry_ratio": 0.8},
    {"leakage_coefficient": 1.5e-12},
    {"friction_direction_ratio": 1.4},
)
#: the effects of the README's close-the-loop tables (the twin cannot hide a pressure gain error or a
#: second-order LVDT lag: those need the graph)
CLOSE_LOOP_EFFECTS = ("none", "valve_null_bias", "valve_deadband", "load_spring", "pressure_sensor_offset",
                      "payload_mass")
PASSIVE_SIGMA1 = 300.0  # N s/m, inside the LuGre bound alpha2 alpha0 / alpha1 = 445 of the defaults


def seed_range(sweep: str, n: int) -> list[int]:
    """The first ``n`` seeds of a sweep: friction map (22 recordings a seed: 500, 600, ..), bulk
    modulus (two: 10, 20, ..), close-the-loop cycle (three runs: 1, 11, 21, ..).

    Parameters
    ----------
    sweep : str
        ``"friction"``, ``"fluid"`` or ``"cycle"`` (:data:`SEED_RANGES`).
    n : int
        Number of seeds.

    Returns
    -------
    list of int
    """
    first, step = SEED_RANGES[sweep]
    return [first + step * i for i in range(n)]


def _log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


def spread(per_seed: dict, worst: str = "abs") -> dict:
    """Range of one figure over seeds.

    Parameters
    ----------
    per_seed : dict
        seed -> value (nan for a seed where the figure does not exist, e.g. unidentified).
    worst : str
        Which seed is the worst: ``"abs"`` the largest ``abs(value)`` (a signed error), ``"min"``
        the smallest (a figure that must be large, e.g. a drop), ``"max"`` the largest (one that
        must be small, e.g. an RMS error).

    Returns
    -------
    dict
        ``per_seed``, ``min``, ``max``, ``median``, ``mean``, ``sd`` (sample standard deviation),
        ``worst`` (value), ``worst_seed`` and the three-sigma bounds ``low_3sd`` = mean - 3 sd,
        ``high_3sd`` = mean + 3 sd, ``bound_3sd`` = max(|low_3sd|, |high_3sd|); seeds without a
        value are listed under ``missing``.
    """
    pick = {"abs": lambda d: max(d, key=lambda s: abs(d[s])), "min": lambda d: min(d, key=d.get),
            "max": lambda d: max(d, key=d.get)}[worst]
    ok = {s: float(v) for s, v in per_seed.items() if v is not None and np.isfinite(v)}
    out = {"per_seed": {str(s): (None if v is None or not np.isfinite(v) else float(v)) for s, v in per_seed.items()},
           "missing": [s for s in per_seed if s not in ok]}
    if not ok:
        return out
    v = np.array(list(ok.values()))
    w = pick(ok)
    sd = float(np.std(v, ddof=1)) if v.size > 1 else math.nan
    mean = float(np.mean(v))
    out.update(min=float(v.min()), max=float(v.max()), median=float(np.median(v)), mean=mean, sd=sd,
               worst=ok[w], worst_seed=w, low_3sd=mean - 3 * sd, high_3sd=mean + 3 * sd,
               bound_3sd=max(abs(mean - 3 * sd), abs(mean + 3 * sd)))
    return out


# -- identification --------------------------------------------------------------------------------
def fluid_truth(base):
    """The true plant of the bulk-modulus runs: ``base`` with beta and Cv off by :data:`FLUID_TRUTH_SCALE`.

    Parameters
    ----------
    base : PlantParameters
        The parameters the tool is given.

    Returns
    -------
    PlantParameters
        The true plant (beta [Pa] and Cv [m^3/(s V sqrt(Pa))] scaled).
    """
    return base.replace(**{k: s * base[k] for k, s in FLUID_TRUTH_SCALE.items()})


def fluid_recordings(seed: int):
    """The bulk-modulus sweep's inputs for ``seed``: (base parameters the tool gets, true plant,
    the two sine recordings through 16-bit ADCs).

    Parameters
    ----------
    seed : int
        Noise seed.

    Returns
    -------
    tuple
        (PlantParameters, PlantParameters, list of Recording).
    """
    from ..identify import experiments as E
    from ..model.parameters import load_parameters

    base = load_parameters()
    truth = fluid_truth(base)
    return base, truth, E.bulk_modulus_recordings(truth, seed=seed, sensors=E.adc_sensors(), n_sub=FLUID_N_SUB)


def fluid_run(seed: int) -> dict:
    """Bulk modulus and valve coefficient of one seed: relative errors against the true plant.

    Parameters
    ----------
    seed : int
        Noise seed of the first of the two sine recordings.

    Returns
    -------
    dict
        ``{"beta": rel, "Cv": rel, "beta_stderr_rel": ..., "Cv_stderr_rel": ...}`` (dimensionless, signed).
    """
    from ..identify.bulk_modulus import identify_bulk_modulus

    base, truth, recs = fluid_recordings(seed)
    r = identify_bulk_modulus(recs, base)
    out = {n: r.estimates[n].value / truth[n] - 1.0 for n in FLUID_NAMES}
    for n in FLUID_NAMES:
        out[f"{n}_stderr_rel"] = r.estimates[n].stderr / r.estimates[n].value
    return out


def friction_own_run(seed: int) -> dict:
    """The friction map on the thesis rig simulated with ``seed`` (nominal friction off).

    Parameters
    ----------
    seed : int
        Noise seed of the first of the 22 valve-step recordings.

    Returns
    -------
    dict
        :func:`friction_errors` (relative errors, interval coverage) and ``segment_counts``.
    """
    from ..identify import experiments as E
    from ..identify.friction_map import identify_friction_map
    from ..model.parameters import load_parameters

    truth = load_parameters()
    recs = E.friction_step_recordings(truth, sensors=E.adc_sensors(), seed=seed, n_sub=FRICTION_N_SUB)
    r = identify_friction_map(recs, E.nominal_off(truth), progress=lambda m: None)
    return friction_errors(r, _friction_truth(truth)) | {"segment_counts": r.details["segment_counts"]}


def _friction_truth(p) -> dict:
    t = {n: float(p[n]) for n in FRICTION_NAMES if n != "stiction_N"}
    t["stiction_N"] = t["alpha0"] + t["alpha1"]
    return t


def friction_errors(result, truth: dict) -> dict:
    """Relative errors of a friction-map result against ``truth``.

    Parameters
    ----------
    result : IdentResult
        :func:`~hydraulic_ros.identify.friction_map.identify_friction_map`'s result.
    truth : dict
        name -> true value (SI) for :data:`FRICTION_NAMES`.

    Returns
    -------
    dict
        ``{"rel": {name: relative error, nan if unidentified}, "covered": {name: truth inside the
        95 % interval, None if unidentified}}``.
    """
    rel, covered = {}, {}
    for n in FRICTION_NAMES:
        e = result.estimates.get(n)
        if e is None or not e.identified:
            rel[n], covered[n] = math.nan, None
            continue
        rel[n] = e.value / truth[n] - 1.0
        covered[n] = bool(e.interval is not None and e.interval[0] <= truth[n] <= e.interval[1])
    return {"rel": rel, "covered": covered}


def shared_folder(path: str | None = None) -> str:
    """The shared recordings folder (``--shared-recordings``, ``$HYDRAULIC_ROS_SHARED_RECORDINGS``,
    ``../shared/recordings`` or the suite's copy ``test/data/shared_recordings`` under the working
    directory); one line naming where it looked if none has ``friction-steps``.

    Parameters
    ----------
    path : str, optional
        The folder given on the command line.

    Returns
    -------
    str
        The folder.

    Raises
    ------
    CliError
        If none of the candidates has ``friction-steps``.
    """
    cands = [path] if path else [os.environ.get("HYDRAULIC_ROS_SHARED_RECORDINGS"), os.path.join("..", "shared", "recordings"),
                                 os.path.join("test", "data", "shared_recordings")]
    cands = [c for c in cands if c]
    for c in cands:
        if os.path.isdir(os.path.join(c, "friction-steps")):
            return c
    raise CliError("shared recordings (a folder with friction-steps/) not found in " + ", ".join(cands)
                   + "; give --shared-recordings DIR")


def steady_parts(folder: str, names=FAST_STEPS, t_from: float = STEADY_FROM_S):
    """The recordings ``names`` of ``folder`` from ``t_from`` on (steady sliding only).

    Parameters
    ----------
    folder : str
        The friction-steps folder.
    names : sequence of str
        File names in it.
    t_from : float
        Start of the kept part [s].

    Returns
    -------
    list of Recording
    """
    from ..recording import Recording, read_recording

    recs = []
    for n in names:
        r = read_recording(os.path.join(folder, n))
        k = int(round(t_from / r.dt))
        recs.append(Recording(t=r.t[k:], u=r.u[k:], x_v=r.x_v[k:], x_p=r.x_p[k:], p1=r.p1[k:], p2=r.p2[k:],
                              source=r.source))
    return recs


def friction_shared(folder: str) -> dict:
    """The friction map of the shared friction-steps set (all 22 steps, base parameters the package's)
    and of its fast steps' steady sliding alone, against the set's truth.json.

    Parameters
    ----------
    folder : str
        The shared recordings folder (holding ``friction-steps/``).

    Returns
    -------
    dict
        ``truth``; ``whole_set`` and ``steady_sliding_only`` as :func:`friction_errors` (the
        latter with ``unidentified``, the former with ``wall_s``, s).
    """
    from ..identify.friction_map import identify_friction_map
    from ..model.parameters import load_parameters
    from .identify import _load_inputs

    steps = os.path.join(folder, "friction-steps")
    with open(os.path.join(steps, "truth.json"), encoding="utf-8") as fh:
        raw = json.load(fh)
    truth = {n: float(raw[n]) for n in FRICTION_NAMES if n in raw}
    truth["stiction_N"] = truth["alpha0"] + truth["alpha1"]
    t0 = time.perf_counter()
    _, recs = _load_inputs("friction-map", [steps])
    whole = friction_errors(identify_friction_map(recs, load_parameters(), progress=lambda m: None), truth)
    whole["wall_s"] = time.perf_counter() - t0  # reading the 22 files and the identification (no plot)
    steady = identify_friction_map(steady_parts(steps), load_parameters(), progress=lambda m: None)
    st = friction_errors(steady, truth)
    st["unidentified"] = [n for n in FRICTION_NAMES if not steady.estimates[n].identified]
    return {"truth": truth, "whole_set": whole, "steady_sliding_only": st}


def identify_sweep(n_seeds: int = 10, shared: str | None = None) -> dict:
    """The identification figures of the README (module doc).

    Parameters
    ----------
    n_seeds : int
        Seeds of the simulated experiments (bulk modulus, friction map on the own simulator).
    shared : str, optional
        The shared recordings folder (:func:`shared_folder`).

    Returns
    -------
    dict
        ``valve_frf_thesis_A1``, ``bulk_modulus``, ``friction_map_own_simulator`` (spreads of the
        relative errors), ``friction_map_shared``, ``wall_s``.
    """
    from ..identify import experiments as E
    from ..identify.valve_frf import identify_valve_frf
    from ..recording import read_thesis_table

    t0 = time.perf_counter()
    folder = shared_folder(shared)
    v = identify_valve_frf(read_thesis_table("A1"))
    out = {"valve_frf_thesis_A1": {"tau_ms": v.estimates["tau"].value * 1e3, "tau_d_ms": v.estimates["tau_d"].value * 1e3,
                                   "bandwidth_hz": v.estimates["bandwidth_hz"].value,
                                   "residual_ratio": v.details["residual_ratio"], "better_model": v.details["better_model"]}}
    _log(f"bulk modulus, {n_seeds} seeds")
    runs = {s: fluid_run(s) for s in seed_range("fluid", n_seeds)}
    out["bulk_modulus"] = {"setup": f"true beta x{FLUID_TRUTH_SCALE['beta']}, Cv x{FLUID_TRUTH_SCALE['Cv']} of the base "
                                    f"parameters given to the tool; sines {SEED_RANGES['fluid'][1]} seeds apart; 16-bit ADCs; "
                                    f"n_sub {FLUID_N_SUB}",
                           **{n: spread({s: r[n] for s, r in runs.items()}) for n in FLUID_NAMES},
                           **{f"{n}_stderr_rel": spread({s: r[f"{n}_stderr_rel"] for s, r in runs.items()})
                              for n in FLUID_NAMES}}
    runs = {}
    for s in seed_range("friction", n_seeds):
        _log(f"friction map, own simulator, seed {s}")
        runs[s] = friction_own_run(s)
    out["friction_map_own_simulator"] = {
        "setup": "thesis rig (defaults' friction), 22 valve steps, nominal friction "
                 + ", ".join(f"{k} {v:g}" for k, v in E.FRICTION_NOMINAL_OFF.items())
                 + f", beta +10 %, Cv -10 %; 16-bit ADCs; n_sub {FRICTION_N_SUB}",
        "rel": {n: spread({s: r["rel"][n] for s, r in runs.items()}) for n in FRICTION_NAMES},
        "intervals_missing_truth": {n: [s for s, r in runs.items() if r["covered"][n] is False] for n in FRICTION_NAMES},
        "unidentified": {n: [s for s, r in runs.items() if r["covered"][n] is None] for n in FRICTION_NAMES},
        "segment_counts_min": {k: min(r["segment_counts"].get(k, 0) for r in runs.values())
                               for k in ("pre-sliding", "stick-slip", "steady")}}
    _log("friction map, shared friction-steps set")
    out["friction_map_shared"] = friction_shared(folder)
    out["wall_s"] = time.perf_counter() - t0
    return out


# -- the demo's figures (hydraulic-demo --json) -------------------------------------------------------
DEMO_TOLERANCE_SCALES = (1.0, 0.3, 0.1, 0.01)  # the integrator's rtol and atol times these (1: the demo's)
DEMO_SEED0 = 1


def demo_figures(report: dict) -> dict:
    """The README's demo figures from a report.

    Parameters
    ----------
    report : dict
        :func:`~.demo.build_report`'s report.

    Returns
    -------
    dict
        ``step``, ``sine``, ``chattering``, ``thesis_eps_step``, ``thesis_eps_chattering_ratio`` and
        the ``robustness`` rows (SI units: s, %, m, V/s, J).
    """
    out = {"step": dict(report["step"]), "sine": dict(report["sine"]), "chattering": dict(report["chattering"]),
           "thesis_eps_step": dict(report["thesis_gains"]["step"]),
           "thesis_eps_chattering_ratio": report["thesis_gains"]["chattering"]["ratio"]}
    out["robustness"] = [{k: row[k] for k in ("sigma1", "stiction_scale", "passive", "reach_time_s",
                                             "friction_released_energy_j", "smc_steady_state_error_m",
                                             "smc_rms_error_m", "p_steady_state_error_m", "p_rms_error_m",
                                             "released_energy_j")}
                         | {"smc_eps05_steady_state_error_m": row["smc_eps05"]["steady_state_error_m"],
                            "smc_eps05_rms_error_m": row["smc_eps05"]["rms_error_m"]}
                         for row in report.get("robustness", [])]
    return out


def demo_sweep(n_seeds: int = 10) -> dict:
    """The demo's figures (noise-free, as ``hydraulic-demo --json`` prints them) at the integrator
    tolerances x :data:`DEMO_TOLERANCE_SCALES` (how far the numbers are numerical; a scale at which
    a run cannot meet its error test is reported with the error), and the step and
    sine with typical sensor noise over seeds ``1 .. n_seeds`` (how far they are one realisation).

    Parameters
    ----------
    n_seeds : int
        Sensor-noise seeds of the noisy step and sine runs.

    Returns
    -------
    dict
        ``tolerance_scales``: scale -> :func:`demo_figures`; ``noise``: spreads of the step's settling
        time [s], overshoot [%] and steady-state error [m], the sine's RMS and max error [m].
    """
    from ..exceptions import IntegrationError
    from ..model.parameters import load_parameters
    from ..sim import thesis_runs as tr
    from ..sim.closed_loop import SensorModel
    from .demo import build_report

    t0 = time.perf_counter()
    p = load_parameters()
    out = {"tolerance_scales": {}}
    for sc in DEMO_TOLERANCE_SCALES:
        _log(f"demo report, integrator tolerances x{sc:g}")
        try:
            out["tolerance_scales"][f"{sc:g}"] = demo_figures(build_report(p, tolerance_scale=sc)[0])
        except IntegrationError as exc:  # the figure does not exist at this tolerance: say so
            out["tolerance_scales"][f"{sc:g}"] = {"integration_error": str(exc)}
    seeds = list(range(DEMO_SEED0, DEMO_SEED0 + n_seeds))
    step, sine = {}, {}
    _log(f"step and sine with sensor noise, seeds {seeds[0]}-{seeds[-1]}")
    for s in seeds:
        step[s] = tr.run_step(p, tr.STEP_GAINS_1KHZ, sensors=SensorModel.typical(), seed=s)[1]
        sine[s] = tr.run_sine(p, tr.SINE_GAINS_1KHZ, sensors=SensorModel.typical(), seed=s)[1]
    out["noise"] = {"seeds": seeds,
                    **{f"step_{k}": spread({s: m[k] for s, m in step.items()}, worst="max")
                       for k in ("settling_time_s", "overshoot_pct", "steady_state_error_m")},
                    **{f"sine_{k}": spread({s: m[k] for s, m in sine.items()}, worst="max")
                       for k in ("rms_error_m", "max_error_m")}}
    out["wall_s"] = time.perf_counter() - t0
    return out


# -- controller compensation (in process) ---------------------------------------------------------
def compensation_run(plant, model, seed: int) -> dict:
    """The close-the-loop cycle's references in process (the thesis step, 4 s, then the sine, 12 s)
    with typical sensor noise of ``seed``; ``plant`` the truth, ``model`` the controller's. Returns
    the cycle's metrics (:func:`~.close_loop.tracking_metrics`): ``{"step": ..., "sine": ...}``."""
    from ..control.references import Sine
    from ..sim.closed_loop import SensorModel, simulate_closed_loop
    from .close_loop import SINE_DURATION, SINE_OFFSET, START, STEP_DURATION, tracking_metrics
    from .graph_demo import SINE, default_gains

    r = simulate_closed_loop(plant, default_gains(), Sine(offset=SINE_OFFSET, t0=STEP_DURATION, **SINE),
                             STEP_DURATION + SINE_DURATION, initial_position=START, n_sub=2, model_params=model,
                             sensors=SensorModel.typical(), seed=seed)
    return tracking_metrics(r.t, r["x_p_true"])[0]


@functools.lru_cache(maxsize=128)
def _clean_run(seed: int, sigma1: float | None) -> dict:
    base = _compensation_base(sigma1)
    return compensation_run(base, base, seed)


def _compensation_base(sigma1: float | None):
    from ..model.parameters import load_parameters

    p = load_parameters()
    return p if sigma1 is None else p.replace(sigma1=sigma1)


def compensation_case(effect: dict, seed: int, sigma1: float | None = PASSIVE_SIGMA1) -> dict:
    """One effect and seed: the clean plant, the effect hidden (before) and the effect also in the
    controller's model (after). Sine RMS [m] after the sine's first second, step steady-state
    error [m], and their ratios.

    Parameters
    ----------
    effect : dict
        Extension parameters of the effect (PlantParameters names, SI units).
    seed : int
        Sensor-noise seed, shared by the three runs.
    sigma1 : float or None
        Bristle damping of plant and model [N s/m]; None: the package's (the thesis plant).

    Returns
    -------
    dict
    """
    base = _compensation_base(sigma1)
    plant = base.replace(**effect)
    runs = {"clean": _clean_run(seed, sigma1), "before": compensation_run(plant, base, seed),
            "after": compensation_run(plant, plant, seed)}
    out = {f"{k}_m": m["sine"]["rms_error_m"] for k, m in runs.items()}
    out.update({f"{k}_step_sse_m": m["step"]["steady_state_error_m"] for k, m in runs.items()})
    out.update(drop=1.0 - out["after_m"] / out["before_m"], after_over_clean=out["after_m"] / out["clean_m"],
               before_over_clean=out["before_m"] / out["clean_m"])
    return out


#: the compensation figures and their worst seed (spread's ``worst``): the effect must cost tracking
#: (before: least is worst), the compensation must remove it (after: most is worst)
COMPENSATION_FIGURES = {"clean_m": "max", "before_m": "min", "after_m": "max", "drop": "min",
                        "after_over_clean": "max", "before_over_clean": "min", "clean_step_sse_m": "max",
                        "before_step_sse_m": "min", "after_step_sse_m": "max"}
#: the thesis plant's compensable step errors (docs/results/diagnosis.md, Closing the loop: the step is what shows there)
THESIS_STEP_EFFECTS = ({"valve_null_bias": 0.12}, {"deadband_width": 0.25})


def compensation_sweep(n_seeds: int = 8) -> dict:
    """Every effect of :data:`COMPENSATION_EFFECTS` on the passive plant, and those of
    :data:`THESIS_STEP_EFFECTS` on the thesis plant, over seeds ``1 .. n_seeds``.

    Parameters
    ----------
    n_seeds : int, optional
        Seeds per effect.

    Returns
    -------
    dict
        ``seeds``, the per-effect results of each section (``effects``, ``thesis_plant``), ``wall_s`` [s].
    """
    t0 = time.perf_counter()
    seeds = list(range(COMPENSATION_SEED0, COMPENSATION_SEED0 + n_seeds))
    out = {"seeds": seeds}
    for section, effects, sigma1 in (("effects", COMPENSATION_EFFECTS, PASSIVE_SIGMA1),
                                     ("thesis_plant", THESIS_STEP_EFFECTS, None)):
        out[section] = {}
        for eff in effects:
            name = next(iter(eff))
            _log(f"compensation {name}, sigma1 {sigma1 or 'of the thesis'}")
            runs = {s: compensation_case(eff, s, sigma1) for s in seeds}
            out[section][name] = {k: spread({s: r[k] for s, r in runs.items()}, worst=COMPENSATION_FIGURES[k])
                                  for k in COMPENSATION_FIGURES}
    out["wall_s"] = time.perf_counter() - t0
    return out


# -- close-the-loop cycle (in-process twin) ---------------------------------------------------------
def cycle_figures(r) -> dict:
    """The figures of one cycle that the README's tables state.

    Parameters
    ----------
    r : CycleResult
        :func:`~.close_loop.run_close_the_loop_in_process`'s result.

    Returns
    -------
    dict
        Verdict (effect, leading, params), loaded parameters' relative errors against the hidden
        ones, kept, refused, sine RMS and max error and step steady-state error before and after
        [m], the sine RMS drop.
    """
    v = r.verdict
    loaded = {k: r.loaded_params[k]["new"] / val - 1.0 for k, val in r.hidden.items()
              if k in r.loaded_params and val}
    return {"verdict": v.get("effect"), "leading": v.get("leading"), "verdict_params": v.get("params"),
            "loaded_rel_error": loaded, "kept": r.kept, "refused": r.refused,
            "before_rms_m": r.before["sine"]["rms_error_m"], "after_rms_m": r.after["sine"]["rms_error_m"],
            "before_max_m": r.before["sine"]["max_error_m"], "after_max_m": r.after["sine"]["max_error_m"],
            "before_step_sse_m": r.before["step"]["steady_state_error_m"],
            "after_step_sse_m": r.after["step"]["steady_state_error_m"], "sine_rms_drop": r.improvement()}


def close_loop_sweep(effects=None, n_seeds: int = 5, sigma1: float | None = PASSIVE_SIGMA1,
                     identification_eta: float | None = None) -> dict:
    """The twin's cycle for each effect (default: ``none`` and every shipped effect) and seed.

    Parameters
    ----------
    effects : list of str, optional
        Effect names (``config/effects``), ``none`` for nothing hidden (default :data:`CLOSE_LOOP_EFFECTS`).
    n_seeds : int
        Noise seeds ``1, 11, 21, ...`` (a cycle uses noise_seed, + 1, + 2).
    sigma1 : float or None
        Bristle damping of plant and model [N s/m]; None: the package's (the thesis plant, 1e4).
    identification_eta : float, optional
        Reaching gain of the identification run [m/s^3] (default: the cycle's, 1000).

    Returns
    -------
    dict
        Per effect: per-seed figures, verdict counts and the spread of the sine RMS drop.
    """
    from .close_loop import IDENTIFICATION_ETA, effect_names, run_close_the_loop_in_process

    known = effect_names()
    effects = list(effects or CLOSE_LOOP_EFFECTS)
    bad = [e for e in effects if e not in known]
    if bad:
        raise CliError(f"--effects: unknown {', '.join(bad)}; known: {', '.join(known)}")
    eta = IDENTIFICATION_ETA if identification_eta is None else float(identification_eta)
    seeds = seed_range("cycle", n_seeds)
    t0 = time.perf_counter()
    out = {"sigma1": sigma1, "identification_eta": eta, "seeds": seeds, "effects": {}}
    work = tempfile.mkdtemp(prefix="close-loop-sweep-")
    try:
        for eff in effects:
            runs = {}
            for s in seeds:
                _log(f"close-the-loop twin {eff}, noise_seed {s}")
                r = run_close_the_loop_in_process(eff, os.path.join(work, f"{eff}-{s}"), sigma1=sigma1,
                                                  identification_eta=eta, noise_seed=s, log=lambda m: None)
                runs[s] = cycle_figures(r)
                print(json.dumps({"effect": eff, "noise_seed": s, **to_jsonable(runs[s])}), file=sys.stderr, flush=True)
            verdicts = {}
            for f in runs.values():
                verdicts[f["verdict"]] = verdicts.get(f["verdict"], 0) + 1
            out["effects"][eff] = {
                "verdicts": verdicts, "right": sum(f["verdict"] == eff for f in runs.values()),
                "sine_rms_drop": spread({s: f["sine_rms_drop"] for s, f in runs.items()}, worst="min"),
                "before_rms_m": spread({s: f["before_rms_m"] for s, f in runs.items()}, worst="max"),
                "after_rms_m": spread({s: f["after_rms_m"] for s, f in runs.items()}, worst="max"),
                "loaded_rel_error": {k: spread({s: f["loaded_rel_error"].get(k, math.nan) for s, f in runs.items()})
                                     for k in sorted({k for f in runs.values() for k in f["loaded_rel_error"]})},
                "per_seed": {str(s): f for s, f in runs.items()}}
    finally:
        shutil.rmtree(work, ignore_errors=True)
    out["wall_s"] = time.perf_counter() - t0
    return out


# -- command line (hydraulic-bench) ---------------------------------------------------------------
COMMANDS = ("identify-sweep", "demo-sweep", "compensation-sweep", "close-loop-sweep")


def add_options(ap) -> None:
    """Add the sweeps' options to hydraulic-bench's parser.

    Parameters
    ----------
    ap : argparse.ArgumentParser
        The parser.
    """
    ap.add_argument("--seeds", type=int, default=None,
                    help="sweeps: number of noise seeds (identify-sweep 10, demo-sweep 10, compensation-sweep 8, "
                         "close-loop-sweep 5)")
    ap.add_argument("--shared-recordings", metavar="DIR", default=None,
                    help="identify-sweep: folder holding friction-steps/ (default $HYDRAULIC_ROS_SHARED_RECORDINGS, "
                         "../shared/recordings, test/data/shared_recordings)")
    ap.add_argument("--sigma1", default=None,
                    help=f"close-loop-sweep: plant and model sigma1 in N s/m, or 'thesis' (default {PASSIVE_SIGMA1:g})")
    ap.add_argument("--effects", default=None, help="close-loop-sweep: comma-separated effects (default: all and none)")
    ap.add_argument("--identification-eta", type=float, default=None,
                    help="close-loop-sweep: eta of the identification run, m/s^3 (default 1000)")


def run(what: str, args) -> dict:
    """Run the sweep ``what`` with hydraulic-bench's parsed ``args``.

    Parameters
    ----------
    what : str
        One of :data:`COMMANDS`.
    args : argparse.Namespace
        The parsed options (:func:`add_options`).

    Returns
    -------
    dict
        The sweep's figures. Raises :class:`CliError` (one line) on a bad option.
    """
    if args.seeds is not None and not 1 <= args.seeds <= 50:
        raise CliError(f"--seeds must be 1..50, got {args.seeds}")
    if what == "identify-sweep":
        return identify_sweep(args.seeds or 10, args.shared_recordings)
    if what == "demo-sweep":
        return demo_sweep(args.seeds or 10)
    if what == "compensation-sweep":
        return compensation_sweep(args.seeds or 8)
    sigma1 = PASSIVE_SIGMA1
    if args.sigma1 is not None:
        if args.sigma1 == "thesis":
            sigma1 = None
        else:
            try:
                sigma1 = float(args.sigma1)
            except ValueError:
                raise CliError(f"--sigma1 must be a number in N s/m or 'thesis', got {args.sigma1!r}") from None
            if not (sigma1 > 0 and math.isfinite(sigma1)):
                raise CliError(f"--sigma1 must be > 0 N s/m, got {args.sigma1}")
    eta = args.identification_eta
    if eta is not None and not (eta > 0 and math.isfinite(eta)):
        raise CliError(f"--identification-eta must be > 0 m/s^3, got {eta:g}")
    effects = [e.strip() for e in args.effects.split(",") if e.strip()] if args.effects else None
    return close_loop_sweep(effects, args.seeds or 5, sigma1, eta)

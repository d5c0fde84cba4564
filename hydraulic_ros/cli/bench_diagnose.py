"""Benchmark: full diagnosis (recalibration, every catalogue candidate and form, the held-out
judgement) of a 30 s, 1 kHz closed-loop recording."""
from __future__ import annotations

import os
import time


def run_diagnose_benchmark(duration: float = 30.0, seed: int = 11, effects=None) -> dict:
    """Returns {"wall_s", "recording_s", "ratio", "candidates", "verdict", ...} (JIT warmed up first).

    ``effects``: None = the shipped catalogue (what ``hydraulic-diagnose`` tries by default),
    "all" = every effect module, shipped and experimental, or a list of names.

    Parameters
    ----------
    duration : float, optional
        Length of the generated recording [s].
    seed : int, optional
        Noise seed.
    effects : None, str or list of str, optional
        Effects tried, as above.

    Returns
    -------
    dict
        Wall time [s], recording length [s], their ratio, candidates and verdict.
    """
    from ..diagnose import effects as eff
    from ..diagnose.engine import diagnose
    from ..diagnose.generator import generate
    from ..model.parameters import load_parameters
    names = list(eff.ALL) if effects == "all" else (list(effects) if effects else None)
    p = load_parameters()
    diagnose(generate(None, duration=6.0, seed=seed + 1), p, names, log=lambda m: None)  # compile / cache load
    rec = generate({"internal_leakage": 1e-11}, duration=duration, seed=seed, hum=1000.0)
    t0 = time.perf_counter()
    c0 = time.process_time()
    rep = diagnose(rec, p, names, log=lambda m: None).to_json()
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover
        load = None
    return {"wall_s": wall, "recording_s": rec.duration, "ratio": wall / rec.duration,
            "cpu_s": cpu, "cpu_ratio_per_core": cpu / rec.duration / max(os.cpu_count() or 1, 1),
            "load_avg_1min": load, "candidates": len(rep["candidates"]), "forms": len(rep["forms_tried"]),
            "replay_evaluations": rep["method"]["replay_evaluations"], "verdict": rep["verdict"]["effect"]}


OFF = (0.0, 0.05, 0.10, 0.15)  # model errors of the false-alarm study (beta, Cv, alpha0, alpha2, sigma1 each)


RIG_SENSORS = {"pressure_noise_pole": 0.95, "spike_rate": 2e-4, "spike_size": 20.0}
"""A real rig's sensor chain for the studies (``--sensors rig``): AR(1) pressure noise with pole 0.95 at
the same 2 kPa rms, and isolated spikes of 20 noise levels, one in 5000 samples on x_p, p1 and p2."""


def sensor_chain(sensors: str, hum: bool):
    """The generator's sensor chain of a study: ``white`` (independent white noise, as the thesis model)
    or ``rig`` (:data:`RIG_SENSORS`); 1 kPa of 60 Hz hum when ``hum``.

    Parameters
    ----------
    sensors : str
        ``"white"`` or ``"rig"``.
    hum : bool
        Add 1 kPa of 60 Hz hum to the pressures.

    Returns
    -------
    object
        The generator's sensor chain (SI units).
    """
    from ..diagnose.generator import SensorChain

    return SensorChain(hum_amplitude=1000.0 if hum else 0.0, **(RIG_SENSORS if sensors == "rig" else {}))


def _clean_case(args):
    """(seed, verdict, best candidate gain, its effect) of one clean generator recording (worker process)."""
    from ..diagnose.engine import diagnose
    from ..diagnose.generator import generate, model_off
    from ..model.parameters import load_parameters
    seed, controller, off, hum, duration, sensors = args
    p = load_parameters()
    rec = generate(None, duration=duration, seed=seed, controller=controller,
                   params=model_off(p, off, seed) if off else None, chain=sensor_chain(sensors, hum))
    rep = diagnose(rec, p, log=lambda m: None).to_json()
    best = max(rep["candidates"], key=lambda c: c["heldout_chi2_gain"])
    return seed, rep["verdict"]["effect"], float(best["heldout_chi2_gain"]), best["effect"]


def run_false_alarm_study(count: int = 40, first_seed: int = 100, duration: float = 20.0, workers: int = 2,
                          log=None, sensors: str = "white") -> dict:
    """False-alarm rate of the diagnosis on clean recordings from the project's generator: ``count``
    recordings (seeds ``first_seed``...), the model the diagnosis is told off by 0/5/10/15 % in turn,
    sliding-mode and proportional loops alternating in fours, 60 Hz hum on every third, ``sensors``
    ``white`` or ``rig`` (:func:`sensor_chain`). A false alarm is any verdict but ``none``. Returns the
    rate, the largest held-out gain of any candidate (against the verdict's significance of 100) and
    every case.

    Parameters
    ----------
    count : int, optional
        Number of recordings.
    first_seed : int, optional
        Seed of the first.
    duration : float, optional
        Length of each [s].
    workers : int, optional
        Worker processes.
    log : callable, optional
        Progress lines.
    sensors : str, optional
        ``"white"`` or ``"rig"``.

    Returns
    -------
    dict
        Rate, largest held-out gain and the cases.
    """
    import sys

    from .processes import single_threaded_pool
    log = log or (lambda m: print(m, file=sys.stderr))
    jobs = [(first_seed + i, ("smc", "p")[(i // 4) % 2], OFF[i % 4], i % 3 == 0, duration, sensors) for i in range(count)]
    t0 = time.perf_counter()
    cases = []
    with single_threaded_pool(workers) as pool:
        for (seed, verdict, gain, effect), job in zip(pool.map(_clean_case, jobs), jobs):
            cases.append({"seed": seed, "controller": job[1], "model_off": job[2], "hum": job[3],
                          "verdict": verdict, "best_gain": gain, "best_effect": effect})
            log(f"false-alarm study: {len(cases)}/{count} seed {seed} {job[1]} off {job[2]:.0%}: {verdict} "
                f"(best candidate {effect}, gain {gain:.0f})")
    alarms = [c for c in cases if c["verdict"] != "none"]
    from ..diagnose.thresholds import SIGNIFICANT_GAIN
    return {"recordings": count, "sensors": sensors, "false_alarms": len(alarms), "rate": len(alarms) / count,
            "max_candidate_gain": max(c["best_gain"] for c in cases), "significant_gain": SIGNIFICANT_GAIN,
            "wall_s": time.perf_counter() - t0, "alarms": alarms, "cases": cases}


# two effects at once: (effect A, its size, effect B, its size); sizes as the generator's single-effect proofs
PAIRS = (
    ("load_spring", (3000.0, 0.06), "valve_null_bias", -0.1),
    ("internal_leakage", 3e-12, "valve_asymmetry", 0.8),
    ("payload_mass", 3.0, "valve_deadband", 0.25),
    ("friction_drift", 0.01, "internal_leakage", 3e-12),
    ("direction_dependent_friction", 1.3, "valve_null_bias", 0.1),
    ("pressure_sensor_offset", ("p2", 2e4), "valve_asymmetry", 0.75),
    ("load_spring", (3000.0, 0.06), "internal_leakage", 5e-12),
    ("valve_transport_delay", 2e-3, "payload_mass", 3.0),
    ("sensor_lag", 5e-3, "valve_null_bias", -0.1),
    ("entrained_air", 0.1, "direction_dependent_friction", 1.3),
    ("valve_deadband", 0.25, "load_spring", (3000.0, 0.06)),
    ("supply_pressure_drop", 1.5e10, "payload_mass", 4.0),
    ("position_dependent_friction", 4.0, "valve_null_bias", 0.1),
    ("pressure_sensor_gain", ("p2", 1.04), "internal_leakage", 3e-12),
    ("valve_asymmetry", 0.75, "friction_drift", 0.01),
    ("internal_leakage", 3e-12, "valve_null_bias", 0.1),
    ("valve_deadband", 0.2, "valve_asymmetry", 0.8),
    ("payload_mass", 4.0, "load_spring", (3000.0, 0.06)),
    ("valve_transport_delay", 2e-3, "internal_leakage", 3e-12),
    ("sensor_lag", 5e-3, "direction_dependent_friction", 1.3),
    ("direction_dependent_friction", 1.3, "valve_deadband", 0.25),
    ("entrained_air", 0.1, "payload_mass", 3.0),
)


def pair_job(i: int, first_seed: int = 300, sensors: str = "rig", duration: float = 20.0) -> tuple:
    """The arguments of pair ``i`` in :func:`run_pair_study`: (index, seed, controller, sensors, duration);
    the sliding-mode and proportional loops alternate."""
    return i, first_seed + i, ("smc", "p")[i % 2], sensors, duration


def pair_recording(job: tuple):
    """The two-effect generator recording of a :func:`pair_job` (the model off by 10 %, hum on every
    third pair) and the nominal parameters the diagnosis is told: (recording, parameters)."""
    from ..diagnose.generator import generate, model_off
    from ..model.parameters import load_parameters
    i, seed, controller, sensors, duration = job
    a, va, b, vb = PAIRS[i]
    p = load_parameters()
    rec = generate({a: va, b: vb}, duration=duration, seed=seed, controller=controller, params=model_off(p, 0.1, seed),
                   chain=sensor_chain(sensors, i % 3 == 0))
    return rec, p


def _pair_case(args):
    """(index, verdict effect, named effects, between, statement) of one two-effect recording."""
    from ..diagnose.engine import diagnose
    rec, p = pair_recording(args)
    v = diagnose(rec, p, log=lambda m: None).to_json()["verdict"]
    return args[0], v["effect"], [e["effect"] for e in v["effects"]], v.get("between") or [], v["statement"]


def classify_pair(truth: set, verdict: str, named: list, between: list) -> str:
    """``right`` (both named, nothing else), ``partly`` (one named or an ambiguous verdict naming one
    of them, nothing wrong), ``wrong`` (any named effect outside the pair) or ``missed`` (none or
    unexplained).

    Parameters
    ----------
    truth : set of str
        The two effects in the recording.
    verdict : str
        The verdict's effect (or ``ambiguous``, ``none``, ...).
    named : list of str
        Effects the report names.
    between : list of str
        Effects an ambiguous verdict is between.

    Returns
    -------
    str
        ``right``, ``partly``, ``wrong`` or ``missed``.
    """
    if any(n not in truth for n in named) or (verdict not in ("none", "unexplained", "ambiguous") and verdict not in truth):
        return "wrong"
    if set(named) == truth:
        return "right"
    if named or (verdict == "ambiguous" and set(between) & truth):
        return "partly"
    return "missed"


def run_pair_study(count: int | None = None, first_seed: int = 300, duration: float = 20.0, workers: int = 2,
                   sensors: str = "rig", log=None) -> dict:
    """The diagnosis on two-effect recordings from the project's generator (:data:`PAIRS`, the model off
    by 10 %, ``sensors`` as :func:`sensor_chain`, sliding-mode and proportional loops alternating).
    Returns the counts of right, partly right, wrong and missed verdicts, and every case.

    Parameters
    ----------
    count : int, optional
        Number of recordings (None: one per pair).
    first_seed : int, optional
        Seed of the first.
    duration : float, optional
        Length of each [s].
    workers : int, optional
        Worker processes.
    sensors : str, optional
        ``"white"`` or ``"rig"``.
    log : callable, optional
        Progress lines.

    Returns
    -------
    dict
        Counts and cases.
    """
    import sys

    from .processes import single_threaded_pool
    log = log or (lambda m: print(m, file=sys.stderr))
    n = len(PAIRS) if count is None else min(count, len(PAIRS))
    jobs = [pair_job(i, first_seed, sensors, duration) for i in range(n)]
    t0 = time.perf_counter()
    cases = []
    with single_threaded_pool(workers) as pool:
        for i, verdict, named, between, statement in pool.map(_pair_case, jobs):
            a, va, b, vb = PAIRS[i]
            kind = classify_pair({a, b}, verdict, named, between)
            cases.append({"pair": [a, b], "sizes": [va, vb], "seed": first_seed + i, "verdict": verdict,
                          "named": named, "between": between, "result": kind, "statement": statement[:400]})
            log(f"pair study: {len(cases)}/{n} {a} + {b}: {verdict} {named or between or ''} -> {kind}")
    counts = {k: sum(c["result"] == k for c in cases) for k in ("right", "partly", "wrong", "missed")}
    return {"pairs": n, "sensors": sensors, **counts, "wall_s": time.perf_counter() - t0, "cases": cases}


if __name__ == "__main__":
    import json
    import sys
    print(json.dumps(run_diagnose_benchmark(effects="all" if "--all" in sys.argv else None)))


def _sweep_case(args):
    """(set, index, seed, outcome, parameter error, verdict effect) of one proof case (worker process)."""
    from ..diagnose.engine import diagnose
    from ..diagnose.proofs import SETS, generate_case, judge_case
    from ..model.parameters import load_parameters
    set_name, i, seed, duration, sensors = args
    case = SETS[set_name][i]
    rec, size = generate_case(case, seed, duration, chain=sensor_chain(sensors, case.hum))
    v = diagnose(rec, load_parameters(), log=lambda m: None).to_json()["verdict"]
    outcome, err = judge_case(case, size, v)
    return set_name, i, seed, outcome, err, v["effect"], v["statement"][:300]


def run_sweep(set_name: str = "catalogue", seeds: int = 5, first_seed: int = 10, duration: float = 20.0,
              workers: int = 2, sensors: str = "white", log=None) -> dict:
    """Every case of a proof set (:data:`hydraulic_ros.diagnose.proofs.SETS`: ``catalogue``, ``extreme``,
    ``small``) over ``seeds`` seeds each (``first_seed`` + 100 * case + 0..seeds-1), the generator's
    recordings with the model 10 % off: counts of right / ambiguous / unexplained / none / wrong
    verdicts, the main parameter's relative error (median, worst) over the right ones, and every run.

    Parameters
    ----------
    set_name : str, optional
        Proof set.
    seeds : int, optional
        Seeds per case.
    first_seed : int, optional
        Base seed.
    duration : float, optional
        Length of each recording [s].
    workers : int, optional
        Worker processes.
    sensors : str, optional
        ``"white"`` or ``"rig"``.
    log : callable, optional
        Progress lines.

    Returns
    -------
    dict
        Verdict counts, relative errors [1] and runs.
    """
    import sys

    import numpy as np

    from ..diagnose.proofs import SETS
    from .processes import single_threaded_pool
    log = log or (lambda m: print(m, file=sys.stderr))
    cases = SETS[set_name]
    jobs = [(set_name, i, first_seed + 100 * i + k, duration, sensors) for i in range(len(cases)) for k in range(seeds)]
    t0 = time.perf_counter()
    runs = []
    with single_threaded_pool(workers) as pool:
        for _, i, seed, outcome, err, effect, statement in pool.map(_sweep_case, jobs):
            c = cases[i]
            runs.append({"effect": c.effect, "size": c.size, "seed": seed, "outcome": outcome, "error": err,
                         "verdict": effect, "statement": statement, "expected": c.expected})
            log(f"sweep {set_name}: {len(runs)}/{len(jobs)} {c.effect} {c.size} seed {seed}: {outcome}"
                + (f" (error {err:.3g})" if err is not None else f" ({effect})"))
    counts = {k: sum(r["outcome"] == k for r in runs) for k in ("right", "ambiguous", "unexplained", "none", "wrong")}
    counts["as_expected"] = sum(r["outcome"] == r["expected"] for r in runs)
    errs = [r["error"] for r in runs if r["outcome"] == "right" and not isinstance(r["size"], dict)]  # relative only
    per_case = {}
    for r in runs:
        key = f"{r['effect']} {r['size']}"
        d = per_case.setdefault(key, {"right": 0, "as_expected": 0, "expected": r["expected"], "runs": 0,
                                      "worst_error": 0.0})
        d["runs"] += 1
        d["right"] += r["outcome"] == "right"
        d["as_expected"] += r["outcome"] == r["expected"]
        if r["error"] is not None:
            d["worst_error"] = max(d["worst_error"], r["error"])
    return {"set": set_name, "cases": len(cases), "seeds": seeds, "sensors": sensors, "runs": len(runs), **counts,
            "median_error": float(np.median(errs)) if errs else None, "worst_error": float(max(errs)) if errs else None,
            "per_case": per_case, "wall_s": time.perf_counter() - t0, "all": runs}


def _shared_case(args):
    """(folder, name, report) of one shared recording (worker process)."""
    from ..diagnose.engine import MIN_DURATION, diagnose
    from ..model.parameters import load_parameters
    from ..recording import read_recording
    folder, name = args
    rec = read_recording(os.path.join(folder, f"{name}.csv.gz"), min_duration_s=MIN_DURATION, regularise=True)
    return folder, name, diagnose(rec, load_parameters(), log=lambda m: None).to_json()


def shared_truth_check(truth: dict, rep: dict) -> dict:
    """One shared recording's report against its truth file: ``right`` (the effect or an accepted
    verdict, every ``also`` effect named), and the main parameter's relative error where named.

    Parameters
    ----------
    truth : dict
        The recording's truth file.
    rep : dict
        The diagnosis report (JSON).

    Returns
    -------
    dict
        ``right`` and the main parameter's relative error [1].
    """
    v = rep["verdict"]
    ok = {truth["effect"]} | set(truth.get("accept", []))
    e = v["effect"]
    right = (e in ok) if e != "ambiguous" else ("ambiguous:*" in ok or any(f"ambiguous:{n}" in ok for n in v["between"]))
    named = {x["effect"]: x for x in v.get("effects") or []}
    right = right and all(a in named for a in truth.get("also", []))
    out = {"truth": truth["effect"], "also": truth.get("also", []), "verdict": e, "named": sorted(named),
           "right": bool(right), "errors": {}}
    for eff, param, value in [(truth["effect"], truth.get("param"), truth.get("value"))]:
        if param and value is not None and eff in named and param in named[eff]["params"]:
            out["errors"][eff] = (named[eff]["params"][param] - value) / abs(value)
    return out


def run_shared_study(root: str | None = None, folders=("independent", "structural"), workers: int = 2,
                     log=None) -> dict:
    """The diagnosis on every recording of the shared folders the project did not make (default
    ``../shared/recordings`` or ``$HYDRAULIC_ROS_SHARED_RECORDINGS``), each checked against its truth:
    right count per folder, main-parameter errors, the recalibration of the clean ones, and every
    verdict.

    Parameters
    ----------
    root : str, optional
        The shared recordings folder.
    folders : sequence of str, optional
        Subfolders studied.
    workers : int, optional
        Worker processes.
    log : callable, optional
        Progress lines.

    Returns
    -------
    dict
        Counts, relative errors [1] and verdicts.
    """
    import json
    import sys

    from .processes import single_threaded_pool
    log = log or (lambda m: print(m, file=sys.stderr))
    root = root or os.environ.get("HYDRAULIC_ROS_SHARED_RECORDINGS") or os.path.join(
        os.path.dirname(__file__), "..", "..", "..", "shared", "recordings")
    jobs = []
    for f in folders:
        d = os.path.join(root, f)
        if not os.path.isdir(d):
            raise FileNotFoundError(f"shared recordings folder {d} not found")
        jobs += [(d, n[:-len(".csv.gz")]) for n in sorted(os.listdir(d)) if n.endswith(".csv.gz")]
    t0 = time.perf_counter()
    rows = []
    with single_threaded_pool(workers) as pool:
        for folder, name, rep in pool.map(_shared_case, jobs):
            with open(os.path.join(folder, f"{name}.truth.json"), encoding="utf-8") as fh:
                truth = json.load(fh)
            row = {"folder": os.path.basename(folder), "name": name, **shared_truth_check(truth, rep),
                   "statement": rep["verdict"]["statement"][:300], "wall_s": rep["wall_s"]}
            if truth["effect"] == "none":
                row["recalibration_errors"] = {k: (rep["calibration"][k]["fitted"] - v) / v
                                               for k, v in truth.get("true_plant_differs_from_defaults", {}).items()
                                               if k in rep["calibration"]}
            rows.append(row)
            log(f"shared: {len(rows)}/{len(jobs)} {name}: {row['verdict']} {row['named']} "
                f"({'right' if row['right'] else 'WRONG'})")
    summary = {}
    for f in folders:
        mine = [r for r in rows if r["folder"] == f]
        errs = [abs(e) for r in mine for e in r["errors"].values()]
        summary[f] = {"recordings": len(mine), "right": sum(r["right"] for r in mine),
                      "worst_parameter_error": max(errs) if errs else None}
    return {"summary": summary, "wall_s": time.perf_counter() - t0, "recordings": rows}

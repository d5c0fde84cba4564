"""Benchmark: full diagnosis (recalibration, every catalogue candidate and form, the held-out
judgement) of a 30 s, 1 kHz closed-loop recording."""
from __future__ import annotations

import os
import time


def run_diagnose_benchmark(duration: float = 30.0, seed: int = 11, effects=None) -> dict:
    """Returns {"wall_s", "recording_s", "ratio", "candidates", "verdict", ...} (JIT warmed up first).

    ``effects``: None = the shipped catalogue (what ``hydraulic-diagnose`` tries by default),
    "all" = every effect module, shipped and experimental, or a list of names."""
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


def _clean_case(args):
    """(seed, verdict, best candidate gain, its effect) of one clean generator recording (worker process)."""
    from ..diagnose.engine import diagnose
    from ..diagnose.generator import generate, model_off
    from ..model.parameters import load_parameters
    seed, controller, off, hum, duration = args
    p = load_parameters()
    rec = generate(None, duration=duration, seed=seed, controller=controller,
                   params=model_off(p, off, seed) if off else None, hum=1000.0 if hum else 0.0)
    rep = diagnose(rec, p, log=lambda m: None).to_json()
    best = max(rep["candidates"], key=lambda c: c["heldout_chi2_gain"])
    return seed, rep["verdict"]["effect"], float(best["heldout_chi2_gain"]), best["effect"]


def run_false_alarm_study(count: int = 40, first_seed: int = 100, duration: float = 20.0, workers: int = 2,
                          log=None) -> dict:
    """False-alarm rate of the diagnosis on clean recordings from the project's generator: ``count``
    recordings (seeds ``first_seed``...), the model the diagnosis is told off by 0/5/10/15 % in turn,
    sliding-mode and proportional loops alternating in fours, 60 Hz hum on every third. A false alarm
    is any verdict but ``none``. Returns the rate, the largest held-out gain of any candidate (against
    the verdict's significance of 100) and every case."""
    import sys

    from .processes import single_threaded_pool
    log = log or (lambda m: print(m, file=sys.stderr))
    jobs = [(first_seed + i, ("smc", "p")[(i // 4) % 2], OFF[i % 4], i % 3 == 0, duration) for i in range(count)]
    t0 = time.perf_counter()
    cases = []
    with single_threaded_pool(workers) as pool:
        for (seed, verdict, gain, effect), job in zip(pool.map(_clean_case, jobs), jobs):
            cases.append({"seed": seed, "controller": job[1], "model_off": job[2], "hum": job[3],
                          "verdict": verdict, "best_gain": gain, "best_effect": effect})
            log(f"false-alarm study: {len(cases)}/{count} seed {seed} {job[1]} off {job[2]:.0%}: {verdict} "
                f"(best candidate {effect}, gain {gain:.0f})")
    alarms = [c for c in cases if c["verdict"] != "none"]
    return {"recordings": count, "false_alarms": len(alarms), "rate": len(alarms) / count,
            "max_candidate_gain": max(c["best_gain"] for c in cases), "significant_gain": 100.0,
            "wall_s": time.perf_counter() - t0, "alarms": alarms, "cases": cases}


if __name__ == "__main__":
    import json
    import sys
    print(json.dumps(run_diagnose_benchmark(effects="all" if "--all" in sys.argv else None)))

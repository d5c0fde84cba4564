"""Benchmark: full diagnosis (every shipped candidate) of a 30 s, 1 kHz closed-loop recording."""
from __future__ import annotations

import time


def run_diagnose_benchmark(duration: float = 30.0, seed: int = 11) -> dict:
    """Returns {"wall_s", "recording_s", "ratio", "candidates", "verdict"} (JIT warmed up first)."""
    from ..diagnose.engine import diagnose
    from ..diagnose.generator import generate
    from ..model.parameters import load_parameters
    p = load_parameters()
    diagnose(generate(None, "closed", 6.0, seed=seed + 1), p, log=lambda m: None)  # compile / cache load
    rec = generate({"internal_leakage": 1e-11}, "closed", duration, seed=seed)
    t0 = time.perf_counter()
    rep, _ = diagnose(rec, p, log=lambda m: None)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "recording_s": rec.duration, "ratio": wall / rec.duration,
            "candidates": len(rep["candidates"]), "verdict": rep["verdict"]["effect"]}


if __name__ == "__main__":
    import json
    print(json.dumps(run_diagnose_benchmark()))

"""hydraulic-bench: speed figures (benchmarks, not tests).

    hydraulic-bench sim [--json]       simulator: real-time factors, speed-up vs solve_ivp (Radau)
    hydraulic-bench loop [--json]      node graph at 1 kHz over DDS: rate, latency, CPU
    hydraulic-bench lockstep [--json]  lockstep graph: simulated seconds per wall second
    hydraulic-bench diagnose [--json]  full diagnosis of a 30 s recording: wall time / recording time
    hydraulic-bench identify-sweep | demo-sweep | compensation-sweep | close-loop-sweep [--seeds N] [--json]
                                       accuracy figures over noise seeds (bench_accuracy.py)
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np

from . import bench_accuracy
from .common import CliError, OneLineParser, print_json, run_cli


def _rtf_single(params, gains, ref, duration: float, reps: int) -> tuple[float, dict]:
    """Median real-time factor of ``reps`` runs of one trajectory, and the last run's integrator stats."""
    from ..sim.closed_loop import simulate_closed_loop

    walls = []
    for _ in range(reps):
        t0 = time.perf_counter()
        r = simulate_closed_loop(params, gains, ref, duration)
        walls.append(time.perf_counter() - t0)
    return duration / float(np.median(walls)), {k: r.meta[k] for k in ("substeps", "rejected_substeps")} | {"run": r}


def bench_sim(duration: float = 10.0, batch: int = 64) -> dict:
    from ..model.parameters import load_parameters
    from ..sim.closed_loop import simulate_batch, simulate_closed_loop
    from ..sim.reference import reference_closed_loop
    from ..sim.thesis_runs import STEP_GAINS_1KHZ, step_reference

    p = load_parameters()
    stiff = p.replace(sigma1=8e5)
    g = STEP_GAINS_1KHZ
    ref = step_reference()
    load_before = os.getloadavg()
    print("[bench] compiling (numba cache)...", file=sys.stderr, flush=True)
    simulate_closed_loop(p, g, ref, 0.1)
    simulate_batch([p, p], g, ref, 0.1)
    rtf, st = _rtf_single(p, g, ref, duration, 7)
    rtf_stiff, st_stiff = _rtf_single(stiff, g, ref, duration, 7)
    rng = np.random.default_rng(0)
    # a parameter-uncertainty batch: sigma1 log-uniform over the thesis' range, stiction and beta +-25 / 20 %
    variants = [p.replace(sigma1=float(10 ** rng.uniform(np.log10(1.64e3), np.log10(8e5))),
                          alpha0=p["alpha0"] * float(rng.uniform(0.75, 1.25)),
                          beta=p["beta"] * float(rng.uniform(0.8, 1.2))) for _ in range(batch)]
    t0 = time.perf_counter()
    simulate_batch(variants, g, ref, duration)
    wall_batch = time.perf_counter() - t0
    print("[bench] solve_ivp Radau reference (rtol 1e-9), about a minute...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    _, Y, _ = reference_closed_loop(p, g, ref, duration)
    wall_ref = time.perf_counter() - t0
    r = st.pop("run")
    st_stiff.pop("run")
    return {
        "duration_s": duration,
        "control_step_s": 1e-3,
        "wall_single_s": duration / rtf,
        "rtf_single": rtf,
        "substeps_per_control_step": st["substeps"] / (duration / 1e-3),
        "rtf_single_sigma1_8e5": rtf_stiff,
        "substeps_per_control_step_sigma1_8e5": st_stiff["substeps"] / (duration / 1e-3),
        "batch_size": batch,
        "wall_batch_s": wall_batch,
        "rtf_batch": batch * duration / wall_batch,
        "wall_solve_ivp_s": wall_ref,
        "speedup_vs_solve_ivp": wall_ref * rtf / duration,
        "position_rms_error_m": float(np.sqrt(np.mean((r["x_p_true"] - Y[:, 2]) ** 2))),
        "pressure_rms_error_pa": float(max(np.sqrt(np.mean((r["p1_true"] - Y[:, 4]) ** 2)),
                                           np.sqrt(np.mean((r["p2_true"] - Y[:, 5]) ** 2)))),
        "cores": os.cpu_count(),
        "load_average_1min_before_after": [load_before[0], os.getloadavg()[0]],
    }


def main_impl(argv=None) -> int:
    ap = OneLineParser(prog="hydraulic-bench", description="speed benchmarks")
    ap.add_argument("what", choices=["sim", "loop", "lockstep", "diagnose", "false-alarms", *bench_accuracy.COMMANDS])
    ap.add_argument("--count", type=int, default=40, help="false-alarms: clean generator recordings (default 40)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--duration", type=float, default=None, help="seconds (sim: 10, loop: 20, lockstep: 8 simulated, false-alarms: 20 per recording)")
    ap.add_argument("--cpu-latency-us", type=int, default=0,
                    help="loop, lockstep: hold this PM QoS CPU wake-up latency during the run (/dev/cpu_dma_latency, as cyclictest "
                         "does; 0 = polling idle, the default); -1: no request")
    ap.add_argument("--rt-priority", type=int, default=None,
                    help="loop: SCHED_FIFO priority of the plant and controller (default $HYDRAULIC_ROS_RT_PRIORITY or 50; "
                         "0 = normal scheduling); the estimator runs 10 below")
    bench_accuracy.add_options(ap)
    args = ap.parse_args(argv)
    if args.duration is not None and not args.duration > 0:
        raise CliError(f"--duration must be > 0 s, got {args.duration:g}")
    if args.what in bench_accuracy.COMMANDS:
        res = bench_accuracy.run(args.what, args)
    elif args.what == "sim":
        res = bench_sim(args.duration or 10.0)
    elif args.what == "loop":
        from .bench_loop import run_loop_benchmark

        if args.cpu_latency_us < -1 or (args.rt_priority is not None and not 0 <= args.rt_priority <= 99):
            raise CliError("--cpu-latency-us must be >= -1 and --rt-priority 0..99")
        res = run_loop_benchmark(duration_s=args.duration or 20.0, cpu_latency_us=args.cpu_latency_us,
                                 rt_priority=args.rt_priority)
    elif args.what == "lockstep":
        from .bench_loop import run_lockstep_benchmark

        if args.cpu_latency_us < -1:
            raise CliError("--cpu-latency-us must be >= -1")
        res = run_lockstep_benchmark(sim_seconds=args.duration or 8.0, cpu_latency_us=args.cpu_latency_us)
    elif args.what == "false-alarms":
        from .bench_diagnose import run_false_alarm_study

        if not 1 <= args.count <= 1000:
            raise CliError(f"--count must be 1..1000 recordings, got {args.count}")
        res = run_false_alarm_study(count=args.count, duration=args.duration or 20.0)
    else:
        from .bench_diagnose import run_diagnose_benchmark

        res = run_diagnose_benchmark()
    if args.json:
        print_json(res)
    else:
        for k, v in res.items():
            print(f"{k}: {v}")
    return 0


def main(argv=None) -> int:
    return run_cli(main_impl, argv, prog="hydraulic-bench")


if __name__ == "__main__":
    sys.exit(main())

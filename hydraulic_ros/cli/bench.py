"""``hydraulic-bench``: the commands behind the project's figures (benchmarks, not tests).

One sub-command per figure set (``hydraulic-bench NAME --help`` for its options; ``--json`` prints
everything):

    sim                 simulator: real-time factors, speed-up against solve_ivp (Radau), accuracy
    loop                node graph at 1 kHz over DDS: rate, latency, overruns (--load N busy processes)
    controller-cycle    the controller's own work per sample, without DDS (us)
    rig-step            emulator + bridge + controller, a 20 mm step under load: settled / stopped / oscillating
    lockstep            lockstep graph: simulated seconds per wall second
    daq-auth            cost per datagram of the DAQ link's MAC and replay window
    diagnose            full diagnosis of a 30 s recording: wall time over recording time
    shared              the diagnosis on every shared recording against its truth
    sweep               the generator's proof cases over seeds (--set catalogue|extreme|small)
    false-alarms        clean generator recordings (--sensors white|rig): verdicts other than none
    pairs               two-effect generator recordings: right, partly right, wrong, missed
    identify-sweep, demo-sweep, compensation-sweep, close-loop-sweep
                        accuracy figures over noise seeds (bench_accuracy.py)

Bad options: one line, exit 2 (:func:`.common.run_cli`).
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
    """Benchmark of the simulator: single runs (default and stiff plant), a parameter batch and the Radau reference.

    Parameters
    ----------
    duration : float, optional
        Simulated time of each run [s].
    batch : int, optional
        Number of plant variants of the batch run.

    Returns
    -------
    dict
        Wall times [s], real-time factors [1], substeps per 1 ms control step, and the simulator's
        position [m] and pressure [Pa] RMS differences from Radau (progress lines go to stderr).
    """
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


def _duration(args, default: float) -> float:
    if args.duration is None:
        return default
    if not args.duration > 0:
        raise CliError(f"--duration must be > 0 s, got {args.duration:g}")
    return args.duration


def _sim(args):
    return bench_sim(_duration(args, 10.0))


def _loop(args):
    from .bench_loop import run_loop_benchmark

    if args.cpu_latency_us < -1 or (args.rt_priority is not None and not 0 <= args.rt_priority <= 99):
        raise CliError("--cpu-latency-us must be >= -1 and --rt-priority 0..99")
    return run_loop_benchmark(duration_s=_duration(args, 20.0), cpu_latency_us=args.cpu_latency_us,
                              rt_priority=args.rt_priority, load=args.load)


def _controller_cycle(args):
    from .bench_loop import run_controller_cycle_benchmark

    return run_controller_cycle_benchmark()


def _rig_step(args):
    from .bench_loop import run_rig_step

    return run_rig_step(load=args.load, duration_s=_duration(args, 8.0), rt_priority=args.rt_priority or 0)


def _lockstep(args):
    from .bench_loop import run_lockstep_benchmark

    if args.cpu_latency_us < -1:
        raise CliError("--cpu-latency-us must be >= -1")
    return run_lockstep_benchmark(sim_seconds=_duration(args, 8.0), cpu_latency_us=args.cpu_latency_us)


def _daq_auth(args):
    from ..drivers.auth import measure_cost

    return measure_cost()


def _diagnose(args):
    from .bench_diagnose import run_diagnose_benchmark

    return run_diagnose_benchmark()


def _shared(args):
    from .bench_diagnose import run_shared_study

    try:
        return run_shared_study(args.recordings)
    except FileNotFoundError as exc:
        raise CliError(str(exc)) from None


def _sweep(args):
    from .bench_diagnose import run_sweep

    if not 1 <= args.seeds <= 100:
        raise CliError(f"--seeds must be 1..100, got {args.seeds}")
    return run_sweep(args.set, seeds=args.seeds, duration=_duration(args, 20.0), sensors=args.sensors)


def _false_alarms(args):
    from .bench_diagnose import run_false_alarm_study

    if not 1 <= args.count <= 1000:
        raise CliError(f"--count must be 1..1000 recordings, got {args.count}")
    return run_false_alarm_study(count=args.count, duration=_duration(args, 20.0), sensors=args.sensors)


def _pairs(args):
    from .bench_diagnose import PAIRS, run_pair_study

    if args.count is not None and not 1 <= args.count <= len(PAIRS):
        raise CliError(f"--count must be 1..{len(PAIRS)} pairs, got {args.count}")
    return run_pair_study(count=args.count, duration=_duration(args, 20.0), sensors=args.sensors)


def _accuracy(name):
    return lambda args: bench_accuracy.run(name, args)


def _parser() -> OneLineParser:
    ap = OneLineParser(prog="hydraulic-bench", description="the commands behind the project's figures")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=OneLineParser)

    def command(name, func, help_text, duration_help=None):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("--json", action="store_true", help="print the whole result as JSON")
        if duration_help:
            p.add_argument("--duration", type=float, default=None, help=duration_help)
        p.set_defaults(func=func)
        return p

    command("sim", _sim, "simulator speed and accuracy against solve_ivp Radau", "simulated seconds (default 10)")
    for name, func, what, default in (("loop", _loop, "node graph at 1 kHz over DDS: rate, latency, overruns", 20),
                                      ("rig-step", _rig_step, "emulator + bridge + controller: a 20 mm step under load", 8),
                                      ("lockstep", _lockstep, "lockstep graph: simulated seconds per wall second", 8)):
        p = command(name, func, what, f"seconds (default {default})")
        p.add_argument("--cpu-latency-us", type=int, default=0,
                       help="hold this PM QoS CPU wake-up latency during the run (/dev/cpu_dma_latency, as cyclictest "
                            "does; 0 = polling idle, the default); -1: no request")
        p.add_argument("--rt-priority", type=int, default=None,
                       help="SCHED_FIFO priority of the plant and controller (default $HYDRAULIC_ROS_RT_PRIORITY or 50; "
                            "0 = normal scheduling); the estimator runs 10 below")
        p.add_argument("--load", type=_load, default=0 if name == "loop" else 2,
                       help=f"busy processes beside the graph (0..16, default {0 if name == 'loop' else 2})")
    command("controller-cycle", _controller_cycle, "the controller's own work per sample, without DDS (us)")
    command("daq-auth", _daq_auth, "cost per datagram of the DAQ link's MAC and replay window")
    command("diagnose", _diagnose, "full diagnosis of a 30 s recording: wall time over recording time")
    p = command("shared", _shared, "the diagnosis on every shared recording against its truth")
    p.add_argument("--recordings", metavar="DIR", default=None,
                   help="folder holding independent/ and structural/ (default $HYDRAULIC_ROS_SHARED_RECORDINGS or "
                        "../shared/recordings)")
    p = command("sweep", _sweep, "the generator's proof cases over seeds", "seconds per recording (default 20)")
    p.add_argument("--set", choices=("catalogue", "extreme", "small"), default="catalogue",
                   help="the proof set (hydraulic_ros/diagnose/proofs.py)")
    p.add_argument("--seeds", type=int, default=5, help="seeds per case (default 5)")
    p.add_argument("--sensors", choices=("white", "rig"), default="white", help="the generator's sensor chain")
    p = command("false-alarms", _false_alarms, "clean generator recordings: verdicts other than none",
                "seconds per recording (default 20)")
    p.add_argument("--count", type=int, default=40, help="recordings (default 40)")
    p.add_argument("--sensors", choices=("white", "rig"), default="white",
                   help="white sensor noise, or a rig's (AR(1) pressure noise with pole 0.95, spikes)")
    p = command("pairs", _pairs, "two-effect generator recordings: right, partly right, wrong, missed",
                "seconds per recording (default 20)")
    p.add_argument("--count", type=int, default=None, help="pairs (default all)")
    p.add_argument("--sensors", choices=("white", "rig"), default="rig", help="the generator's sensor chain (default rig)")
    for name in bench_accuracy.COMMANDS:
        p = command(name, _accuracy(name), f"accuracy figures over noise seeds: {name} (bench_accuracy.py)")
        bench_accuracy.add_options(p)
    return ap


def _load(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise CliError(f"--load must be a whole number of busy processes, got {text!r}") from None
    if not 0 <= v <= 16:
        raise CliError(f"--load must be 0..16 busy processes, got {v}")
    return v


def main_impl(argv=None) -> int:
    """The command: parse, run the sub-command, print its result."""
    args = _parser().parse_args(argv)
    res = args.func(args)
    if args.json:
        print_json(res)
    else:
        for k, v in res.items():
            print(f"{k}: {v}")
    return 0


def main(argv=None) -> int:
    """Entry point; returns the exit code."""
    return run_cli(main_impl, argv, prog="hydraulic-bench")


if __name__ == "__main__":
    sys.exit(main())

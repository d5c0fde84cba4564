"""hydraulic-demo: the thesis' step and sine in closed loop on the simulated plant.

    hydraulic-demo [--json] [--plots DIR] [--params FILE] [--graph] [--no-robustness] [--tolerance-scale X]
    hydraulic-demo --close-the-loop EFFECT [--json] [--out DIR] [--sigma1 S] [--identification-eta ETA]

Prints the step, sine, chattering and robustness metrics (JSON with --json)
and draws thesis-style figures (7.5-7.12) into DIR. ``--graph`` also runs the
same step and sine through the ROS 2 node graph (separate processes, DDS).
``--close-the-loop EFFECT`` runs the diagnosis-to-controller cycle on the
lockstep graph with EFFECT hidden in plant_sim (``none``: nothing hidden;
:mod:`hydraulic_ros.cli.close_loop`).
"""
from __future__ import annotations

import os
import sys

from ..model.parameters import load_parameters
from ..model.passivity import passivity
from ..sim import thesis_runs as tr
from ..sim.integrator import ATOL, RTOL
from .common import CliError, OneLineParser, positive_float, print_json, run_cli


def _progress(msg: str) -> None:
    print(f"[demo] {msg}", file=sys.stderr, flush=True)


def _gains_dict(g) -> dict:
    return {"lambda1": g.lambda1, "lambda2": g.lambda2, "eta": g.eta, "eps": g.eps, "switching_law": g.switching_law}


def build_report(params, with_robustness: bool = True, start: float = tr.STEP_START, step: float = tr.STEP_SIZE,
                 duration: float = 5.0, tolerance_scale: float = 1.0) -> tuple[dict, dict]:
    """The demo's figures: thesis and 1 kHz gains on the step and the sine, chattering, the
    proportional baseline, passivity, and the robustness table.

    Parameters
    ----------
    params : PlantParameters
        Plant (true plant and controller model).
    with_robustness : bool, optional
        Also run the robustness cases (sigma1 x stiction scale).
    start : float, optional
        Step start position [m].
    step : float, optional
        Step size [m].
    duration : float, optional
        Step run length [s].
    tolerance_scale : float, optional
        Factor on the simulator's rtol and atol (1: its defaults).

    Returns
    -------
    tuple of dict
        (report: metrics in SI units, settling times [s], errors [m], TV(u) [V/s]; runs: the
        :class:`~hydraulic_ros.sim.closed_loop.SimResult` of ``step``, ``sine``, ``thesis_step``).

    Raises
    ------
    IntegrationError
        If a run cannot meet the simulator's tolerance.
    """
    runs = {}
    tol = None if tolerance_scale == 1.0 else (RTOL * tolerance_scale, ATOL * tolerance_scale)
    _progress("thesis gains at 1 kHz (eta 1e4, eps 0.1): step")
    r_thesis, m_thesis = tr.run_step(params, tr.THESIS_STEP_GAINS, duration, start=start, size=step, tolerance=tol)
    chat_thesis = tr.chattering(params, tr.THESIS_STEP_GAINS, tolerance=tol)
    _progress("1 kHz gains: step, sine, chattering")
    r_step, m_step = tr.run_step(params, tr.STEP_GAINS_1KHZ, duration, start=start, size=step, tolerance=tol)
    r_sine, m_sine = tr.run_sine(params, tr.SINE_GAINS_1KHZ, tolerance=tol)
    _, m_sine_thesis = tr.run_sine(params, tr.THESIS_SINE_GAINS, tolerance=tol)
    chat = tr.chattering(params, tr.STEP_GAINS_1KHZ, tolerance=tol)
    _, m_p = tr.run_step(params, tr.ProportionalGains(), tolerance=tol)
    report = {
        "control_rate_hz": 1000.0,
        "gains": {"step": _gains_dict(tr.STEP_GAINS_1KHZ), "sine": _gains_dict(tr.SINE_GAINS_1KHZ)},
        "step": {k: m_step[k] for k in ("settling_time_s", "overshoot_pct", "steady_state_error_m", "rms_error_m")},
        "sine": {k: m_sine[k] for k in ("rms_error_m", "max_error_m")},
        "chattering": chat,
        "thesis_gains": {
            "gains": {"step": _gains_dict(tr.THESIS_STEP_GAINS), "sine": _gains_dict(tr.THESIS_SINE_GAINS)},
            "step": {k: m_thesis[k] for k in ("settling_time_s", "overshoot_pct", "steady_state_error_m", "rms_error_m")},
            "sine": {k: m_sine_thesis[k] for k in ("rms_error_m", "max_error_m")},
            "chattering": chat_thesis,
            "note": ("K/eps = 1e5 1/s needs a sample time below 20 us; at 1 ms the boundary layer only cuts "
                     f"chattering {chat_thesis['ratio']:.1f}x, so eps is raised tenfold (K/eps = 1e4 1/s)"),
        },
        "proportional_baseline": {k: m_p[k] for k in ("settling_time_s", "overshoot_pct", "steady_state_error_m", "rms_error_m")},
    }
    pc = passivity(params)
    report["passivity"] = {"sigma1": pc.sigma1, "bound": pc.bound, "passive": pc.passive, "note": pc.message()}
    if with_robustness:
        n = len(tr.ROBUSTNESS_SIGMA1) * len(tr.ROBUSTNESS_STICTION_SCALE)
        _progress(f"robustness: sigma1 x stiction, controller model at defaults ({n} cases: full command, SMC, "
                  "SMC with eps/2, P)")
        report["robustness"] = [c.to_dict() for c in tr.robustness(params, tr.STEP_GAINS_1KHZ, progress=_progress,
                                                                     start=start, size=step, tolerance=tol)]
    runs.update(step=r_step, sine=r_sine, thesis_step=r_thesis)
    return report, runs


def print_table(report: dict) -> None:
    """Print the report of :func:`build_report` as a table (errors in mm, times in s, TV(u) in V/s)."""
    s, si, c = report["step"], report["sine"], report["chattering"]
    print("20 mm step (lambda1 8, lambda2 32, eta 1e4, eps 1.0, 1 kHz):")
    print(f"  settling (2 %) {s['settling_time_s']:.3f} s, overshoot {s['overshoot_pct']:.2f} %, "
          f"steady-state error {s['steady_state_error_m'] * 1e3:.4f} mm, RMS error {s['rms_error_m'] * 1e3:.2f} mm")
    print("20 mm 0.5 rad/s pi/4 sine (eta 5e4, eps 5.0):")
    print(f"  RMS error {si['rms_error_m'] * 1e3:.3f} mm, max error {si['max_error_m'] * 1e3:.3f} mm (after 1 s)")
    print(f"chattering: TV(u) sgn {c['tv_sgn_per_s']:.1f} V/s, sat {c['tv_sat_per_s']:.1f} V/s, ratio {c['ratio']:.1f}")
    t = report["thesis_gains"]
    print(f"thesis gains at 1 kHz: step settling {t['step']['settling_time_s']:.3f} s, "
          f"chattering ratio only {t['chattering']['ratio']:.1f}x ({t['note']})")
    print(report["passivity"]["note"])
    if "robustness" in report:
        print(f"{'sigma1':>8} {'stict':>5} {'passive':>7} {'reach s':>7} {'released J':>10} {'SMC sse/RMS mm':>15} "
              f"{'eps/2 sse/RMS mm':>16} {'P sse/RMS mm':>13}")
        for r in report["robustness"]:
            e2 = r["smc_eps05"]
            reach = f"{r['reach_time_s']:.2f}" if r["reachable"] else "never"
            print(f"{r['sigma1']:>8.3g} {r['stiction_scale']:>5.2f} {'yes' if r['passive'] else 'no':>7} {reach:>7} "
                  f"{r['friction_released_energy_j']:>10.3g} "
                  f"{r['smc_steady_state_error_m'] * 1e3:>7.3f}/{r['smc_rms_error_m'] * 1e3:<7.2f} "
                  f"{e2['steady_state_error_m'] * 1e3:>8.3f}/{e2['rms_error_m'] * 1e3:<7.2f} "
                  f"{r['p_steady_state_error_m'] * 1e3:>6.3f}/{r['p_rms_error_m'] * 1e3:<6.2f}")
            for law, res in (("SMC", r), ("eps/2", e2)):
                if not res["meets"]:
                    print(f"{'':>10}{law} misses: {res['why']}")
    if "graph" in report:
        g, ip = report["graph"], report["graph"].get("in_process_same_run") or {}
        print("node graph over DDS (lockstep; step 4 s, then the sine from the step's end):")
        if ip.get("step"):
            for name, key, scale in (("step settling", "settling_time_s", 1.0),
                                     ("step steady-state error mm", "steady_state_error_m", 1e3)):
                print(f"  {name}: graph {g['step'][key] * scale:.4f}, in process {ip['step'][key] * scale:.4f}")
        if ip.get("sine"):
            print(f"  sine RMS error mm: graph {g['sine']['rms_error_m'] * 1e3:.4f}, in process {ip['sine']['rms_error_m'] * 1e3:.4f}")
        print(f"  max |x_p graph - in process| {g['max_abs_diff_to_in_process_m']:.2g} m; lockstep "
              f"{g['lockstep_real_time_factor']:.2f}x real time")


def main_impl(argv=None) -> int:
    """The ``hydraulic-demo`` command (argparse); errors raise, :func:`main` turns them into one line."""
    ap = OneLineParser(prog="hydraulic-demo", description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="print the metrics as JSON")
    ap.add_argument("--plots", metavar="DIR", help="write thesis-style figures (PNG) into DIR")
    ap.add_argument("--params", metavar="FILE", help="plant parameter file (ROS params-file layout)")
    ap.add_argument("--graph", action="store_true", help="also run the step and sine over the ROS 2 node graph")
    ap.add_argument("--no-robustness", action="store_true", help="skip the robustness table (12 cases)")
    ap.add_argument("--start", type=float, default=tr.STEP_START, help="step start position [m] (default 0.05)")
    ap.add_argument("--step", type=positive_float("--step"), default=tr.STEP_SIZE, help="step size [m] (default 0.02)")
    ap.add_argument("--duration", type=positive_float("--duration"), default=5.0, help="step run length [s] (default 5)")
    ap.add_argument("--tolerance-scale", type=positive_float("--tolerance-scale"), default=1.0,
                    help="scale the simulator's error tolerances (rtol and atol; default 1; smaller is tighter, e.g. "
                         "0.01 to check that the figures converge). A run that cannot meet them exits 1 naming time and state")
    ap.add_argument("--close-the-loop", metavar="EFFECT", help="hide EFFECT in plant_sim, run the thesis step and sine, "
                    "diagnose the recording, load the written parameters into the running controller, run again "
                    "(none: nothing hidden; effects: the files in config/effects)")
    ap.add_argument("--out", metavar="DIR", help="--close-the-loop: folder for the recording, report, parameter file, "
                    "figure and JSON (default: a new temporary folder)")
    ap.add_argument("--sigma1", type=positive_float("--sigma1"), help="--close-the-loop: bristle damping of plant and "
                    "model [N s/m] (default: the configuration's 1e4)")
    ap.add_argument("--identification-eta", type=positive_float("--identification-eta"), default=1000.0,
                    help="--close-the-loop: reaching gain eta of the recorded run [m/s^3] (default 1000)")
    args = ap.parse_args(argv)
    if args.close_the_loop:
        return _close_the_loop(args)
    if args.plots and os.path.exists(args.plots) and not os.path.isdir(args.plots):
        raise CliError(f"--plots {args.plots} exists and is not a directory")
    params = load_parameters(args.params)
    for name, x in (("--start", args.start), ("step target --start + --step", args.start + args.step)):
        if not (0.0 <= x <= params["stroke"]):
            raise CliError(f"{name} = {x:g} m is outside the stroke; allowed: 0 .. {params['stroke']:g} m")
    report, runs = build_report(params, with_robustness=not args.no_robustness, start=args.start, step=args.step,
                                duration=args.duration, tolerance_scale=args.tolerance_scale)
    if args.graph:
        _progress("node graph: plant_sim (lockstep), friction_estimator, smc_controller over DDS")
        try:
            from .graph_demo import run_graph_demo
        except ImportError as exc:  # pragma: no cover - graph part not installed
            raise CliError(f"--graph needs the node graph: {exc}") from None
        g = run_graph_demo(out_dir=args.plots)
        run = g.get("_run", {})
        report["graph"] = {k: v for k, v in g.items() if not k.startswith("_")}
        # the same run in process (simulate_closed_loop: step, then the analytic sine), and the speed
        report["graph"]["in_process_same_run"] = {"step": run.get("in_process", {}).get("step"),
                                                  "sine": run.get("in_process", {}).get("sine_after_step")}
        report["graph"]["max_abs_diff_to_in_process_m"] = run.get("in_process_max_abs_diff_m")
        report["graph"]["lockstep_real_time_factor"] = run.get("lockstep_real_time_factor")
        report["graph"]["wall_time_s"] = run.get("wall_time_s")
        _progress(f"node graph: {run.get('sim_time_s', 0):.1f} s simulated, lockstep "
                  f"{run.get('lockstep_real_time_factor', float('nan')):.2f}x real time, max |x_p - in-process| "
                  f"{run.get('in_process_max_abs_diff_m', float('nan')):.2g} m")
    if args.plots:
        from .plots import draw_demo_plots

        os.makedirs(args.plots, exist_ok=True)
        files = draw_demo_plots(runs, args.plots)
        _progress("plots: " + ", ".join(files))
    if args.json:
        print_json(report)
    else:
        print_table(report)
    return 0


def _close_the_loop(args) -> int:
    from .close_loop import effect_parameters, run_close_the_loop, summary_lines

    effect_parameters(args.close_the_loop)  # an unknown effect: one line, before anything starts
    if args.out and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise CliError(f"--out {args.out} exists and is not a directory")
    res = run_close_the_loop(args.close_the_loop, args.out, sigma1=args.sigma1,
                             identification_eta=args.identification_eta, log=_progress)
    if args.json:
        print_json(res.to_json())
    else:
        print("\n".join(summary_lines(res)))
    return 0


def main(argv=None) -> int:
    """Entry point of ``hydraulic-demo``; returns the exit code."""
    return run_cli(main_impl, argv, prog="hydraulic-demo")


if __name__ == "__main__":
    sys.exit(main())

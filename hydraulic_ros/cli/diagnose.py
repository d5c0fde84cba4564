"""``hydraulic-diagnose``: recalibrate the model on a recording, then locate what is still missing,
name it when the held-out evidence allows, fit it.

    hydraulic-diagnose RECORDING [--params PARAMS.yaml] --out DIR [--effects a,b] [--write-params OUT.yaml]
    hydraulic-diagnose --bode FILE [--valve-model first-order|second-order] [--params P] --out DIR

Writes DIR/report.json, DIR/summary.md and PNG plots; ``--write-params`` also writes the
recalibrated parameters (plus a named effect's) as a ROS parameter file. Progress on stderr.
Exit 0 whenever the diagnosis ran (any verdict); bad input: one line on stderr, exit 2,
nothing written.
"""
from __future__ import annotations

import os
import shutil
import sys
import tempfile

from .common import CliError, OneLineParser, run_cli

PROG = "hydraulic-diagnose"


def _parser():
    p = OneLineParser(prog=PROG, description="Model-discrepancy diagnosis of a recording or of valve Bode data.")
    p.add_argument("recording", nargs="?", help="recording CSV (.csv or .csv.gz) or rosbag2 folder")
    p.add_argument("--bode", help="Bode CSV (f_hz, amplitude_ratio, phase_deg) of the valve")
    p.add_argument("--valve-model", choices=("first-order", "second-order"), default=None,
                   help="valve model for --bode (default: the configuration's two-lag second-order model)")
    p.add_argument("--params", help="parameter file (default: the project's configuration)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--effects", help="comma-separated subset of the catalogue (default: all shipped effects)")
    p.add_argument("--write-params", metavar="OUT.yaml",
                   help="also write the recalibrated parameters (and a named effect's) as a ROS parameter file")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    return p


def main_impl(argv=None) -> int:
    """The command (bad input raises CliError: one line, exit 2, nothing written)."""
    args = _parser().parse_args(argv)
    from ..model.parameters import load_parameters
    from ..recording import read_bode, read_recording
    if (args.recording is None) == (args.bode is None):
        raise CliError("give either a RECORDING or --bode FILE")
    try:
        params = load_parameters(args.params)
    except OSError as e:
        raise CliError(str(e).splitlines()[0]) from None
    names = None
    if args.effects:
        from ..diagnose import effects as eff
        names = [n.strip() for n in args.effects.split(",") if n.strip()]
        bad = [n for n in names if n not in eff.ALL]
        if bad:
            raise CliError(f"unknown effect '{bad[0]}'; known: {', '.join(eff.ALL)}")
    say = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise CliError(f"--out {args.out} exists and is not a folder")
    if args.write_params:
        if os.path.isdir(args.write_params):
            raise CliError(f"--write-params {args.write_params} is a folder, expected a file name")
        folder = os.path.dirname(os.path.abspath(args.write_params))
        if not os.path.isdir(folder):
            raise CliError(f"--write-params {args.write_params}: folder {folder} does not exist")
        if args.bode:
            raise CliError("--write-params needs a RECORDING (a Bode diagnosis fits no plant parameters)")
    if args.bode:
        from ..diagnose.bode import diagnose_bode
        try:
            bd = read_bode(args.bode)
        except OSError as e:
            raise CliError(str(e).splitlines()[0]) from None
        result = diagnose_bode(bd, params, args.valve_model or "second-order", log=say)
    else:
        from ..diagnose.engine import MIN_DURATION, diagnose
        try:
            rec = read_recording(args.recording, min_duration_s=MIN_DURATION, regularise=True)
        except OSError as e:
            raise CliError(str(e).splitlines()[0]) from None
        for w in rec.warnings:
            say(f"{PROG}: warning: {w}")
        try:
            result = diagnose(rec, params, names, log=say)
        except ValueError as e:
            raise CliError(str(e).splitlines()[0]) from None
    write_outputs(result, args.out, args.write_params, source=args.recording or "", plots=not args.no_plots)
    say(f"{PROG}: wrote {args.out}/report.json, summary.md" + ("" if args.no_plots else " and plots")
        + (f", {args.write_params}" if args.write_params else "") + f"; verdict {result.to_json()['verdict']['effect']}")
    return 0


def write_outputs(result, out: str, write_params: str | None = None, source: str = "", plots: bool = True) -> None:
    """Write a diagnosis' report (and its parameter file) through a temporary folder, then move it in
    place: nothing half-written on failure.

    Parameters
    ----------
    result : DiagnosisResult
        The diagnosis.
    out : str
        Output folder.
    write_params : str, optional
        Parameter file to write (SI units).
    source : str, optional
        The recording's name, for the report.
    plots : bool, optional
        Write the figures.
    """
    from ..diagnose.parameter_file import write_parameters
    from ..diagnose.report import write_report

    parent = os.path.dirname(os.path.abspath(out))
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=".diagnose-", dir=parent)
    try:
        write_report(tmp, result, plots=plots)
        if write_params:
            write_parameters(os.path.join(tmp, "_params.yaml"), result.to_json(), source=source)
        os.makedirs(out, exist_ok=True)
        for f in os.listdir(tmp):
            if f != "_params.yaml":
                shutil.move(os.path.join(tmp, f), os.path.join(out, f))
        if write_params:
            os.replace(os.path.join(tmp, "_params.yaml"), write_params)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None) -> int:
    """Entry point; returns the exit code (0 whenever the diagnosis ran, 2 on bad input)."""
    return run_cli(main_impl, argv, prog=PROG)


if __name__ == "__main__":
    sys.exit(main())

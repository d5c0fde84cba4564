"""``hydraulic-identify``: the thesis' identification experiments (chapters III and V) on recordings.

    hydraulic-identify EXPERIMENT RECORDING... [--params BASE.yaml] [--out DIR] [--json]

Prints the estimates with standard errors, writes ``DIR/EXPERIMENT.yaml`` (the
base parameters with the identified ones replaced, ROS params-file layout)
and ``DIR/EXPERIMENT.png`` (the fit). Outputs are written only after the
whole experiment succeeded, each atomically. Bad input: one line on stderr,
exit 2, nothing written. Numerics live in :mod:`hydraulic_ros.identify`.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

from ..exceptions import HydraulicRosError
from .common import CliError, OneLineParser, run_cli, to_jsonable

PROG = "hydraulic-identify"

EXPERIMENTS = {
    "valve-frf": "valve Bode CSV (f_hz, amplitude_ratio, phase_deg; spool over command), e.g. thesis:A1 "
                 "(thesis table A.1). Fits eq. 3.2 and eq. 3.3, reports eq. 3.6; -> tau, tau_d, bandwidth_hz",
    "piston-gain": "piston Bode CSV (thesis:A2, piston LVDT V over valve V) and/or open-loop recordings of a "
                   "valve step (eq. 3.13, command held to the end) or a pulse (eq. 3.16, rest before and after) "
                   "-> K (LVDT V per valve V; metres x 91.86 V/m)",
    "bulk-modulus": "open-loop recordings of sinusoidal valve commands (0.5-2 Hz, a few V), positive-valve "
                    "samples used (eq. 3.28-3.29) -> beta, Cv",
    "stiction": "open-loop recordings of slow valve ramps from rest (~0.3 V/s), one per starting position "
                "(5.2.1) -> stiction_N",
    "friction-map": "any number of open-loop valve-step recordings from rest (or a folder of them; one or more "
                    "held commands each, e.g. +-0.2 .. +-10 V); segments labelled steady / pre-sliding / stick-slip "
                    "/ transient with their reasons; steady sliding pins alpha0, alpha2 (eq. 5.12), the momentum "
                    "balance over creep and stick-slip gives the rest (eq. 5.5-5.7) -> alpha0, alpha1, alpha2, "
                    "v_s, sigma0, sigma1, stiction_N with 95 % intervals, or 'unidentified' with the reason",
    "friction-dynamic": "open-loop recordings of slow valve ramps from rest, until after breakaway (5.3, "
                        "eq. 5.16-5.17 + simulation) -> sigma0, sigma1",
}
MIN_DURATION = {"piston-gain": 0.5, "bulk-modulus": 1.0, "stiction": 1.0, "friction-map": 0.6,
                "friction-dynamic": 1.0}


def _parser() -> OneLineParser:
    epilog = "experiments and the recordings they expect:\n" + "\n".join(
        f"  {k:17s} {v}" for k, v in EXPERIMENTS.items()) + (
        "\n\nRecordings: CSV (t,u,x_v,x_p,p1,p2[,x_ref,p_s]; SI units, uniform sampling) or rosbag2 folders; "
        "Bode CSV: f_hz,amplitude_ratio,phase_deg; 'thesis:A1' / 'thesis:A2' name the packaged thesis tables.")
    p = OneLineParser(prog=PROG, description="Identify plant parameters from recordings (thesis chapters III and V).",
                epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("experiment", choices=list(EXPERIMENTS), metavar="EXPERIMENT",
                   help="one of: " + ", ".join(EXPERIMENTS))
    p.add_argument("recordings", nargs="+", metavar="RECORDING", help="recording CSV / rosbag2 folder / Bode CSV")
    p.add_argument("--params", metavar="BASE.yaml", help="base parameter file (default: the package's)")
    p.add_argument("--out", metavar="DIR", default="identified", help="output folder (default: ./identified)")
    p.add_argument("--json", action="store_true", help="print the estimates as JSON (YAML parameter names)")
    return p


def _is_bode(path: str) -> bool:
    if path.lower().startswith("thesis:"):
        return True
    if os.path.isdir(path) or not os.path.isfile(path):
        return False
    try:
        with open(path, encoding="utf-8") as fh:
            for line in fh:
                s = line.strip()
                if s and not s.startswith("#"):
                    return "f_hz" in [c.strip() for c in s.split(",")]
    except (OSError, UnicodeDecodeError):
        return False
    return False


def _expand_folders(experiment: str, paths):
    """A folder that is not a rosbag2 (no metadata.yaml) but holds recording CSVs stands for those files."""
    out = []
    for path in paths:
        if os.path.isdir(path) and not os.path.isfile(os.path.join(path, "metadata.yaml")):
            files = sorted(f for f in os.listdir(path) if f.endswith((".csv", ".csv.gz")))
            if not files:
                raise CliError(f"{path}: folder holds no recording (.csv, .csv.gz) and is not a rosbag2 folder")
            out += [os.path.join(path, f) for f in files]
        else:
            out.append(path)
    return out


def _load_inputs(experiment: str, paths):
    from ..recording import read_bode, read_recording, thesis_table_path

    bodes, recs = [], []
    paths = _expand_folders(experiment, paths)
    for path in paths:
        if _is_bode(path):
            if experiment not in ("valve-frf", "piston-gain"):
                raise CliError(f"{path} is Bode data; {experiment} needs time-domain recordings")
            if path.lower().startswith("thesis:"):
                try:
                    path = thesis_table_path(path.split(":", 1)[1])
                except ValueError as exc:
                    raise CliError(str(exc)) from None
            bodes.append(read_bode(path))
        else:
            if experiment == "valve-frf":
                if os.path.isfile(path) or os.path.isdir(path):
                    raise CliError(f"valve-frf needs Bode data (f_hz, amplitude_ratio, phase_deg), {path} is not")
                raise CliError(f"recording file not found: {path}")
            recs.append(read_recording(path, min_duration_s=MIN_DURATION.get(experiment, 0.0)))
    return bodes, recs


def _run(experiment, bodes, recs, params):
    from ..identify import (identify_bulk_modulus, identify_friction_dynamic, identify_friction_map,
                            identify_piston_gain, identify_stiction, identify_valve_frf)

    if experiment == "valve-frf":
        if len(bodes) != 1:
            raise CliError("valve-frf takes exactly one Bode data set")
        return identify_valve_frf(bodes[0])
    if experiment == "piston-gain":
        return identify_piston_gain(bodes, recs)
    fun = {"bulk-modulus": identify_bulk_modulus, "stiction": identify_stiction,
           "friction-map": identify_friction_map, "friction-dynamic": identify_friction_dynamic}[experiment]
    return fun(recs, params)


def _write_outputs(result, params, base_path, out_dir, experiment, sources):
    """Validate, render into a temporary folder, then move each file into ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..model.parameters import PlantParameters, write_parameter_file

    new = PlantParameters.from_dict({**params.to_dict(), **result.updates}, source="identified values")
    os.makedirs(out_dir, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=".identify-", dir=out_dir)
    try:
        yaml_tmp = os.path.join(tmp, f"{experiment}.yaml")
        comments = {k: f"identified by {PROG} {experiment}" + (
            f" +- {result.estimates[k].stderr:.3g}" if k in result.estimates else "") for k in result.updates}
        write_parameter_file(yaml_tmp, new.to_dict(), comments=comments)
        with open(yaml_tmp, "r+", encoding="utf-8") as fh:
            body = fh.read()
            fh.seek(0)
            fh.write(f"# {PROG} {experiment} from {', '.join(sources)}\n# base parameters: {base_path}\n" + body)
        png_tmp = os.path.join(tmp, f"{experiment}.png")
        fig = plt.figure(figsize=result.figsize)
        if result.plot is not None:
            result.plot(fig)
        fig.tight_layout()
        fig.savefig(png_tmp, dpi=100)
        plt.close(fig)
        json_tmp = os.path.join(tmp, f"{experiment}.json")
        with open(json_tmp, "w", encoding="utf-8") as fh:
            json.dump(to_jsonable(result.to_json()), fh, indent=2)
        written = []
        for f in (yaml_tmp, png_tmp, json_tmp):
            dst = os.path.join(out_dir, os.path.basename(f))
            os.replace(f, dst)
            written.append(dst)
        return written
    finally:
        for f in os.listdir(tmp):
            os.unlink(os.path.join(tmp, f))
        os.rmdir(tmp)


def main_impl(argv=None) -> int:
    """The command (bad input raises one of the package's errors: one line, exit 2, nothing written)."""
    args = _parser().parse_args(argv)
    from ..model.parameters import load_parameters

    out_existed = os.path.isdir(args.out)
    try:
        params = load_parameters(args.params)
        bodes, recs = _load_inputs(args.experiment, args.recordings)
        result = _run(args.experiment, bodes, recs, params)
        written = _write_outputs(result, params, args.params or "package default", args.out, args.experiment,
                                 args.recordings)
    except OSError as exc:
        raise CliError(f"cannot write outputs into {args.out}: {exc.strerror or exc}") from None
    except HydraulicRosError:
        if not out_existed and os.path.isdir(args.out) and not os.listdir(args.out):
            os.rmdir(args.out)
        raise
    if args.json:
        print(json.dumps(to_jsonable(result.to_json()), indent=2))
    else:
        print(result.summary())
        print("wrote " + ", ".join(written))
    return 0


def main(argv=None) -> int:
    """Entry point; returns the exit code (0 ok, 2 bad input)."""
    return run_cli(main_impl, argv, prog=PROG)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

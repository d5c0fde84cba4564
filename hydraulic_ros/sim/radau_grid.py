"""The simulator against scipy Radau across the thesis' sigma1 range (issue 9's accuracy grid),
and on the rig structures the thesis leaves out (issue 18).

Cases: sigma1 in ``GRID_SIGMA1`` (1.64e3 .. 8e5 N s/m, the rest of the default plant unchanged)
x {open loop with 10 V, 3 V and 0.5 V held for 6 s from rest at 50 mm; the closed-loop SMC
(1 kHz gains) 20 mm step for 8 s}; and each structural effect of ``STRUCTURAL_CASES`` (at the
size of the shared recordings s03-s08) in the same closed loop for ``STRUCTURAL_DURATION``. The
measure is the RMS of the position difference over the 1 ms samples; the target is < 1 um.

References. Radau on the project's own ``plant_rhs``/``plant_jacobian`` at rtol 1e-10 (and
1e-8, to see whether the run is sensitive to breakaway timing: then they differ by > 1 um). For a
sensitive run rtol 1e-10 is not converged either (at sigma1 1.64e3, 3 V it is 13 um from Radau at
rtol 1e-13 with the absolute tolerances / 100, which an explicit DOP853 at rtol 1e-13 matches to
0.26 um), so the reference of a sensitive run is that tight solve (``TIGHT``), and the fast
simulator must be within 1 um of it or no farther from it than Radau at 1e-8 is.

Open loop is one Radau solve per case and runs live in the test (~40 s for the grid). Closed
loop restarts Radau every 1 ms control step (20-40 s a case), so its references are generated
by ``python -m hydraulic_ros.sim.radau_grid --write DIR`` and committed (``test/radau_reference/``:
positions quantised to 1e-11 m, first differences, compressed); each file carries a hash of the
parameter array, controller, setpoint and estimator it was made with, and the test re-runs the
first 0.25 s of every case with Radau live, so stale references fail.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time

import numpy as np

from ..control.estimators import estimator_config
from ..model.parameters import load_parameters
from ..model.sensors import SensorArtefacts
from .closed_loop import SensorModel, simulate_closed_loop, simulate_open_loop
from .reference import reference_closed_loop, reference_open_loop
from .thesis_runs import STEP_GAINS_1KHZ, STEP_START, step_reference

GRID_SIGMA1 = (1.64e3, 1.0e4, 1.0e5, 2.0e5, 4.0e5, 8.0e5)
OPEN_LOOP_COMMANDS = (10.0, 3.0, 0.5)  # V, held
OPEN_LOOP_DURATION = 6.0  # s
CLOSED_LOOP_DURATION = 8.0  # s
TARGET_RMS_M = 1e-6
RTOL, RTOL_COARSE = 1e-10, 1e-8
TIGHT = {"rtol": 1e-13, "atol_scale": 1e-2}
QUANTUM_M = 1e-11  # stored positions are multiples of this
SPOT_CHECK_S = 0.25
DT = 1e-3
# the structural effects at the sizes of the shared recordings s03-s08 (plant changes, sensor artefacts)
STRUCTURAL_CASES = {
    "pressure_line": ({"line_resistance": 1.5e9, "line_volume": 6e-6}, {}),
    "pressure_dependent_friction": ({"friction_pressure_coefficient": 5e-5, "alpha0": 24.0}, {}),
    "load_compliance": ({"load_mass": 0.35, "load_frequency": 30.0, "load_damping_ratio": 0.004}, {}),
    "valve_underlap": ({"underlap_width": 0.35}, {}),
    "position_sensor_nonlinearity": ({}, {"position_quadratic": -0.6, "position_centre": 0.07}),
    "thermal_drift": ({"beta_drift_rate": -0.08 / 30.0, "alpha2_drift_rate": -0.3 / 30.0,
                       "leakage_drift_rate": 1e-12 / 30.0}, {}),
}
STRUCTURAL_DURATION = 3.0  # s


def rms(a, b) -> float:
    """RMS of the difference of two equally long arrays, in their unit.

    Parameters
    ----------
    a, b : array_like
        The two series, e.g. positions [m].

    Returns
    -------
    float
        ``sqrt(mean((a - b)^2))``, in the unit of ``a``.
    """
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def grid_params(sigma1: float):
    """Default plant parameters with ``sigma1`` replaced.

    Parameters
    ----------
    sigma1 : float
        LuGre bristle damping [N s/m].

    Returns
    -------
    PlantParameters
        The default plant with that ``sigma1``.
    """
    return load_parameters().replace(sigma1=float(sigma1))


def case_setup(case) -> tuple:
    """(plant, sensor artefacts, closed-loop duration [s]) of a case: a sigma1 of the grid [N s/m] or
    the name of a structural effect (``STRUCTURAL_CASES``).

    Parameters
    ----------
    case : float or str
        sigma1 [N s/m] or a structural effect's name.

    Returns
    -------
    tuple
        (PlantParameters, SensorArtefacts, duration [s]).
    """
    if isinstance(case, str):
        plant, sensors = STRUCTURAL_CASES[case]
        return load_parameters().replace(**plant), SensorArtefacts(**sensors), STRUCTURAL_DURATION
    return grid_params(case), SensorArtefacts(), CLOSED_LOOP_DURATION


def closed_loop_key(case) -> str:
    """Hash of everything a closed-loop reference depends on besides the equations' code.

    Parameters
    ----------
    case : float or str
        sigma1 [N s/m] or a structural effect's name.

    Returns
    -------
    str
        Hex digest.
    """
    params, sensors, duration = case_setup(case)
    h = hashlib.sha256()
    arrays = [params.to_array(), STEP_GAINS_1KHZ.to_array(), step_reference().to_array(), estimator_config(),
              np.array([duration, DT, RTOL, RTOL_COARSE])]
    if isinstance(case, str):
        arrays.append(sensors.to_array())
    for a in arrays:
        h.update(_key_digits(a).encode())
    return h.hexdigest()


def _key_digits(a) -> str:
    """``a``'s values to 12 significant digits: the derived parameters (exp, sin, powers) differ in their
    last bits between CPUs (numpy's AVX-512 math), which must not make a reference stale."""
    return ",".join(f"{v:.11e}" for v in np.asarray(a, dtype=np.float64).ravel())


# -- open loop (live) ------------------------------------------------------------------------------
def open_loop_case(sigma1: float, u: float) -> dict:
    """Fast simulator and Radau references of one open-loop case: RMS differences [m].

    Parameters
    ----------
    sigma1 : float
        Bristle damping [N s/m].
    u : float
        Held valve command [V].

    Returns
    -------
    dict
        RMS position differences [m] (``fast_vs_r10_m``, ``r8_vs_r10_m``, ...) and ``passes``.
    """
    p = grid_params(sigma1)
    n = int(round(OPEN_LOOP_DURATION / DT))
    _, r10 = reference_open_loop(p, u, OPEN_LOOP_DURATION, DT, STEP_START, rtol=RTOL)
    _, r8 = reference_open_loop(p, u, OPEN_LOOP_DURATION, DT, STEP_START, rtol=RTOL_COARSE)
    fast = simulate_open_loop(p, np.full(n, u), DT, initial_position=STEP_START)["x_p_true"]
    return _judge(fast, r10[:, 2], r8[:, 2],
                  lambda: reference_open_loop(p, u, OPEN_LOOP_DURATION, DT, STEP_START, **TIGHT)[1][:, 2])


def _judge(fast, x10, x8, tight) -> dict:
    d = {"fast_vs_r10_m": rms(fast, x10), "r8_vs_r10_m": rms(x8, x10)}
    d["sensitive"] = d["r8_vs_r10_m"] > TARGET_RMS_M
    if d["sensitive"]:
        xt = tight() if callable(tight) else tight
        d.update(fast_vs_tight_m=rms(fast, xt), r8_vs_tight_m=rms(x8, xt), r10_vs_tight_m=rms(x10, xt))
        d["passes"] = d["fast_vs_tight_m"] < TARGET_RMS_M or d["fast_vs_tight_m"] <= d["r8_vs_tight_m"]
    else:
        d["passes"] = d["fast_vs_r10_m"] < TARGET_RMS_M
    return d


# -- closed loop (committed references) -------------------------------------------------------------
def _encode(x) -> np.ndarray:
    q = np.rint(np.asarray(x) / QUANTUM_M).astype(np.int64)
    return np.diff(q, prepend=0)


def _decode(d) -> np.ndarray:
    return np.cumsum(d) * QUANTUM_M


def reference_file(directory: str, case) -> str:
    """Path of the stored closed-loop Radau reference of a case.

    Parameters
    ----------
    directory : str
        Directory of the references (e.g. ``test/radau_reference``).
    case : float or str
        A sigma1 of ``GRID_SIGMA1`` [N s/m] or the name of a structural effect (``STRUCTURAL_CASES``).

    Returns
    -------
    str
        ``closed_loop_sigma1_<sigma1>.npz`` or ``closed_loop_<effect>.npz`` in ``directory``.
    """
    name = f"closed_loop_{case}.npz" if isinstance(case, str) else f"closed_loop_sigma1_{case:g}.npz"
    return os.path.join(directory, name)


def closed_loop_reference(case, duration: float | None = None, rtol: float = RTOL, **kw):
    """Radau closed loop of a case (a grid sigma1 or a structural effect's name): (t, states, u).

    Parameters
    ----------
    case : float or str
        sigma1 [N s/m] or a structural effect's name.
    duration : float, optional
        Run length [s] (None: the case's).
    rtol : float, optional
        Radau's relative tolerance [1].
    **kw
        Passed to :func:`~hydraulic_ros.sim.reference.reference_closed_loop` (e.g. ``atol_scale``).

    Returns
    -------
    tuple
        (t [s], states (SI units), u [V]).
    """
    params, sensors, full = case_setup(case)
    return reference_closed_loop(params, STEP_GAINS_1KHZ, step_reference(), full if duration is None else duration, DT,
                                 rtol=rtol, sensors=sensors, **kw)


def write_closed_loop_references(directory: str, progress=print, cases=GRID_SIGMA1) -> None:
    """Solve the closed-loop Radau references (rtol 1e-10 and 1e-8, the tight solve where they differ by
    more than ``TARGET_RMS_M``) and store them.

    Parameters
    ----------
    directory : str
        Where to write the ``.npz`` files (created if missing).
    progress : callable, optional
        Called with one line per case (its run time [s] and the R8-R10 RMS difference [m]).
    cases : sequence, optional
        sigma1 values [N s/m] and/or structural effect names; default ``GRID_SIGMA1``.
    """
    os.makedirs(directory, exist_ok=True)
    for case in cases:
        t0 = time.perf_counter()
        _, y10, _ = closed_loop_reference(case)
        _, y8, _ = closed_loop_reference(case, rtol=RTOL_COARSE)
        extra = {}
        if rms(y8[:, 2], y10[:, 2]) > TARGET_RMS_M:  # sensitive: also the tight solve
            extra["x_tight"] = _encode(closed_loop_reference(case, rtol=TIGHT["rtol"], atol_scale=TIGHT["atol_scale"])[1][:, 2])
        meta = {("effect" if isinstance(case, str) else "sigma1"): case, "key": closed_loop_key(case), "rtol": RTOL,
                "rtol_coarse": RTOL_COARSE, "quantum_m": QUANTUM_M,
                "generated_by": "python -m hydraulic_ros.sim.radau_grid --write DIR" + (" --structural" if isinstance(case, str) else "")}
        np.savez_compressed(reference_file(directory, case), x_r10=_encode(y10[:, 2]), x_r8=_encode(y8[:, 2]),
                            meta=np.array(json.dumps(meta)), **extra)
        progress(f"{case}: {time.perf_counter() - t0:.0f} s, R8 vs R10 {rms(y8[:, 2], y10[:, 2]):.2g} m")


def load_closed_loop_reference(directory: str, case) -> dict:
    """Read a stored closed-loop reference.

    Parameters
    ----------
    directory : str
        Directory of the references.
    case : float or str
        A sigma1 [N s/m] or a structural effect name, as for :func:`reference_file`.

    Returns
    -------
    dict
        ``meta`` (generation settings and key), ``x_r10`` and ``x_r8``: piston positions [m] at the
        1 ms samples from Radau at rtol 1e-10 and 1e-8, and ``x_tight`` [m] for a sensitive case.
    """
    with np.load(reference_file(directory, case)) as z:
        d = {"meta": json.loads(str(z["meta"])), "x_r10": _decode(z["x_r10"]), "x_r8": _decode(z["x_r8"])}
        if "x_tight" in z:
            d["x_tight"] = _decode(z["x_tight"])
    return d


def closed_loop_case(directory: str, case) -> dict:
    """Fast simulator against the stored references of one closed-loop case.

    Parameters
    ----------
    directory : str
        Directory of the references.
    case : float or str
        sigma1 [N s/m] or a structural effect's name.

    Returns
    -------
    dict
        RMS position differences [m] and ``passes``, as :func:`open_loop_case`.
    """
    ref = load_closed_loop_reference(directory, case)
    params, sensors, duration = case_setup(case)
    fast = simulate_closed_loop(params, STEP_GAINS_1KHZ, step_reference(), duration, DT,
                                sensors=SensorModel(artefacts=sensors))
    d = _judge(fast["x_p_true"], ref["x_r10"], ref["x_r8"], ref.get("x_tight"))
    d["key_matches"] = ref["meta"]["key"] == closed_loop_key(case)
    return d


def main(argv=None) -> int:
    """Command line of the accuracy grid (``--write DIR``, ``--references DIR``, ``--structural``)."""
    ap = argparse.ArgumentParser(prog="python -m hydraulic_ros.sim.radau_grid", description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", metavar="DIR", help="generate the closed-loop Radau references into DIR")
    ap.add_argument("--references", metavar="DIR", help="compare the closed loop with the references in DIR")
    ap.add_argument("--structural", action="store_true", help="the structural effects' cases (STRUCTURAL_CASES) "
                    "instead of the sigma1 grid")
    args = ap.parse_args(argv)
    cases = tuple(STRUCTURAL_CASES) if args.structural else GRID_SIGMA1
    if args.structural and not (args.write or args.references):
        ap.error("--structural needs --write DIR or --references DIR (its cases are closed loop only)")
    if args.write:
        write_closed_loop_references(args.write, progress=lambda m: print(m, file=sys.stderr, flush=True), cases=cases)
    refs = args.write or args.references
    if args.structural:
        for case in cases:
            print(json.dumps({"effect": case, "closed_loop": True, **closed_loop_case(refs, case)}), flush=True)
        return 0
    for s1 in GRID_SIGMA1:
        for u in OPEN_LOOP_COMMANDS:
            print(json.dumps({"sigma1": s1, "u": u, **open_loop_case(s1, u)}), flush=True)
        if refs:
            print(json.dumps({"sigma1": s1, "closed_loop": True, **closed_loop_case(refs, s1)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

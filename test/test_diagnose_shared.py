"""Proof on recordings the project did not make: ``hydraulic-diagnose`` (the CLI, as a user runs it)
on every recording in ``../shared/recordings/independent/`` (an independent implementation of the
plant-model equations, RK4 at 10 us, its own controller and rig-like sensors: noise, 60 Hz mains hum,
16-bit quantisation; see the README there), checked against each ``NAME.truth.json``.

A verdict is right when it names ``effect`` or one of ``accept`` (``ambiguous:X``: an ambiguous verdict
naming X; ``ambiguous:*``: any ambiguous verdict). Where the truth gives a main parameter (``param``,
``value``) it must be within 2 % on the documented cases (the claim; 30 %, the design page's contract,
on any case the team adds) and ``channel`` must match; where it gives ``where_m`` (a friction change
confined to part of the stroke) the reported ``position_m`` must be within 1 mm. The recordings are
iterated as found (the team holds more cases like them).

All diagnoses run once, in a module fixture: the CLI's entry point (``cli.diagnose.main`` with the
arguments a user types) in two worker processes (one under pytest-xdist: ``workers.pool_size``), one
numba thread each.
"""
import json
from pathlib import Path

import pytest

from shared_data import shared_recordings
from workers import pool_size

from hydraulic_ros.cli.processes import single_threaded_pool
from hydraulic_ros.model.parameters import load_parameters

FOLDER = shared_recordings() / "independent"
COPY = Path(__file__).resolve().parent / "data" / "shared_recordings" / "independent"  # the suite's copy
CASES = sorted(p.name[:-len(".csv.gz")] for p in FOLDER.glob("*.csv.gz"))
CLEAN = [c for c in CASES if json.loads((FOLDER / f"{c}.truth.json").read_text())["effect"] == "none"]


def _run(args):
    """The CLI's entry point on one recording, in a worker process: (name, exit code, stderr)."""
    import contextlib
    import io

    from hydraulic_ros.cli.diagnose import main

    name, out = args
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main([str(FOLDER / f"{name}.csv.gz"), "--out", str(out / name), "--write-params",
                     str(out / f"{name}.yaml"), "--no-plots"])
    return name, code, err.getvalue()


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    out = tmp_path_factory.mktemp("shared")
    with single_threaded_pool(pool_size()) as pool:  # one numba thread per worker
        runs = list(pool.map(_run, [(n, out) for n in CASES]))
    failed = [(n, code, err.strip().splitlines()[-3:]) for n, code, err in runs if code != 0]
    assert not failed, failed
    return {n: (json.loads((out / n / "report.json").read_text()), out / f"{n}.yaml", err) for n, _, err in runs}


def _accepted(truth: dict, verdict: dict) -> bool:
    ok = {truth["effect"]} | set(truth.get("accept", []))
    e = verdict["effect"]
    if e == "ambiguous":
        return "ambiguous:*" in ok or any(f"ambiguous:{n}" in ok for n in verdict["between"])
    return e in ok


def test_case_list_is_the_shared_set():
    assert len(CASES) >= 22 and len(CLEAN) >= 4, (CASES, CLEAN)


# Tolerances at the claims (docs/results/diagnosis.md), measured on this fixed set (no seeds: the
# recordings are what they are): every named main parameter within 1.16 % of its truth (a3's leak;
# the rest within 0.8 %), the clean cases' recalibration within 4.4 % (a4's alpha2, 1004 for 1050; the
# rest within 1.1 %). The margins (2 %, 5 %) leave room for the last digit of a refactoring, not for a
# regression to a multiple of the claim.
PARAMETER_TOLERANCE = 0.02
RECALIBRATION_TOLERANCE = 0.05
CONTRACT_TOLERANCE = 0.3  # the design page's "right": what a case the team holds back is held to
DOCUMENTED = {p.name[:-len(".csv.gz")] for p in COPY.glob("*.csv.gz")}  # the cases the claims were measured on


def _tolerance(name: str) -> float:
    return PARAMETER_TOLERANCE if name in DOCUMENTED else CONTRACT_TOLERANCE


def test_c8_differs_from_its_clean_twin_by_the_sensor_noise_only():
    """c8 (pump ripple) and a1 (clean, exact model) share the reference and the controller. In their
    first 12 s (a hold, then three valve-saturated strokes: where a supply ripple acts most, flow
    ~ sqrt(Ps - p)) every measured channel differs between them by what two independent draws of the
    sensor noise give, sqrt(2) x (5 um (+ 0.67 um quantisation) on x_p, 2 kPa on p1 and p2; the hum
    has the same phase in both), second by second within 10 %: the ripple left no trace a
    recording of these sensors can hold. (Later, in the sine, breakaway instants drift apart by up
    to 0.4 mm: stick-slip timing, which a diagnosis must not read as physics.)"""
    import numpy as np

    from hydraulic_ros.recording import read_recording
    names = ("a1_clean_exact_model", "c8_supply_ripple")
    folder = FOLDER if all((FOLDER / f"{n}.csv.gz").exists() for n in names) else COPY  # a set without the pair
    a, c = (read_recording(str(folder / f"{n}.csv.gz")) for n in names)
    assert np.array_equal(a.x_ref[:24000], c.x_ref[:24000])
    expect = {"x_p": np.sqrt(2.0) * np.hypot(5e-6, 0.1524 / 2 ** 16 / np.sqrt(12)), "p1": np.sqrt(2.0) * 2e3,
              "p2": np.sqrt(2.0) * 2e3}
    for ch, level in expect.items():
        d = (getattr(c, ch)[:12000] - getattr(a, ch)[:12000]).reshape(12, 1000)
        rms = np.sqrt(np.mean(d ** 2, axis=1))
        assert np.all(np.abs(rms / level - 1.0) <= 0.1), (ch, rms, level)


@pytest.mark.parametrize("name", CASES)
def test_verdict_and_main_parameter(reports, name):
    truth = json.loads((FOLDER / f"{name}.truth.json").read_text())
    rep, _, _ = reports[name]
    v = rep["verdict"]
    assert _accepted(truth, v), (truth, v["effect"], v["statement"])
    if v["effect"] == truth["effect"] and "param" in truth:
        got = v["params"][truth["param"]]
        assert abs(got - truth["value"]) <= _tolerance(name) * abs(truth["value"]), (truth["param"], got, truth["value"])
    if v["effect"] == truth["effect"] and "channel" in truth:
        assert v["params"]["channel"] == truth["channel"], v["params"]
    if v["effect"] == truth["effect"] and "where_m" in truth:
        pos, width = v["params"]["position_m"], v["params"]["width_m"]
        allowed = 1e-3 if name in DOCUMENTED else max(0.3 * width, 0.005)  # c3: measured 0.002 mm
        assert abs(pos - truth["where_m"]) <= allowed, (pos, width, truth["where_m"])


@pytest.mark.parametrize("name", CLEAN)
def test_clean_recordings_give_none_with_the_calibration_shown(reports, name):
    """No physics missing (an exact model or one whose beta, Cv, alpha0, alpha2, sigma1 are off): verdict
    none, and the calibration moved each parameter the truth says is off to within 5 % of its true value
    (a recalibration, not an effect)."""
    truth = json.loads((FOLDER / f"{name}.truth.json").read_text())
    rep, _, _ = reports[name]
    assert rep["verdict"]["effect"] == "none", rep["verdict"]["statement"]
    cal = rep["calibration"]
    assert {"beta", "Cv", "alpha0", "alpha2", "sigma1"} <= set(cal)
    for k, true in truth["true_plant_differs_from_defaults"].items():
        tol = RECALIBRATION_TOLERANCE if name in DOCUMENTED else 0.1
        assert abs(cal[k]["fitted"] - true) <= tol * abs(true), (k, cal[k], true)
        lo, hi = cal[k]["ci95"]
        assert lo < cal[k]["fitted"] < hi


def test_mains_hum_is_a_sensor_artefact_never_an_effect(reports):
    """The shared sensor chain adds 1 kPa of 60 Hz hum to both pressure channels: every report finds it
    there (within 15 %), removes it, and no verdict or candidate names it as plant physics."""
    for name, (rep, _, _) in reports.items():
        hum = rep["sensor_artefacts"]["mains_hum"]
        assert set(hum) == {"p1", "p2"}, (name, hum)
        for c, h in hum.items():
            assert abs(h["frequency_hz"] - 60.0) < 0.05 and abs(h["amplitude_pa"] - 1000.0) < 150.0, (name, c, h)
        named = [c for c in rep["candidates"] if c["effect"] == "supply_pressure_ripple"
                 and abs(c["params"]["frequency"] - 60.0) < 1.0 and c.get("explains")]
        assert not named, (name, named)


def test_parameter_file_loads_with_the_recalibration_and_the_named_effect(reports):
    """--write-params: a ROS parameter file PlantParameters loads, every float a float to YAML, holding
    the recalibrated values and, for a named plant-side effect, its extension parameter(s)."""
    import yaml
    expect = {"valve_null_bias": ("valve_null_bias", 0.12), "load_spring": ("load_spring_stiffness", 4000.0),
              "direction_dependent_friction": ("friction_direction_ratio", 1.4),
              "valve_transport_delay": ("valve_delay", 0.003), "valve_deadband": ("deadband_width", 0.25)}
    for name, (rep, path, _) in reports.items():
        raw = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
        assert all(isinstance(v, (float, int)) and not isinstance(v, bool) for v in raw.values()), name
        p = load_parameters(str(path))
        for k, d in rep["calibration"].items():
            if rep["verdict"]["effect"] in ("none", "unexplained", "ambiguous"):
                assert p[k] == pytest.approx(d["fitted"], rel=1e-12), (name, k)
        e = rep["verdict"]["effect"]
        if e in expect:
            key, true = expect[e]
            assert abs(p[key] - true) <= _tolerance(name) * abs(true), (name, key, p[key])

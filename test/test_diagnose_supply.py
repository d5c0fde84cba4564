"""A recorded supply pressure ``p_s`` (optional column, docs/guide/recordings.md) tests the supply
effects directly (``diagnose/supply.py``): a ripple the chambers cannot show (50 kPa at 37 Hz: the
soft oil leaves ~30 Pa of chamber pressure, below the report's detection limit) is named from p_s
through the CLI, a droop is measured, and a clean recording with p_s stays ``none``. Generator
recordings, model 10 % off, the diagnosis told the project's defaults; p_s through the pressure
sensors' noise (2 kPa), 60 Hz hum and 16-bit ADC."""
import json
import os

import pytest
from workers import pool_size

from hydraulic_ros.cli.processes import single_threaded_pool

DURATION = 12.0
CASES = {"clean": (None, "smc", 41), "ripple": ({"supply_pressure_ripple": (5e4, 37.0)}, "p", 42),
         "droop": ({"supply_pressure_drop": 5e9}, "smc", 43)}


def _case(args):
    """(name, report, written parameter file text) of one case, through the CLI (worker process)."""
    import contextlib
    import io

    from hydraulic_ros.cli.diagnose import main
    from hydraulic_ros.diagnose.generator import generate, model_off
    from hydraulic_ros.model.parameters import load_parameters
    from hydraulic_ros.recording import write_recording_csv

    name, folder = args
    effects, controller, seed = CASES[name]
    p = load_parameters()
    rec = generate(effects, duration=DURATION, seed=seed, controller=controller, params=model_off(p, 0.1, seed),
                   hum=1000.0, supply_sensor=True)
    csv = os.path.join(folder, f"{name}.csv")
    write_recording_csv(rec, csv)
    out = os.path.join(folder, name)
    with contextlib.redirect_stderr(io.StringIO()):
        code = main([csv, "--out", out, "--write-params", out + ".yaml", "--no-plots"])
    assert code == 0, name
    with open(os.path.join(out, "report.json")) as f:
        rep = json.load(f)
    with open(out + ".yaml") as f:
        return name, rep, f.read()


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    folder = str(tmp_path_factory.mktemp("supply"))
    with single_threaded_pool(pool_size()) as pool:  # one numba thread per worker
        return {n: (r, y) for n, r, y in pool.map(_case, [(n, folder) for n in CASES])}


def test_ripple_the_chambers_hide_is_named_from_p_s_and_written(reports):
    import yaml
    rep, text = reports["ripple"]
    v = rep["verdict"]
    assert v["effect"] == "supply_pressure_ripple" and v["channel"] == "p_s", v["statement"]
    assert abs(v["params"]["amplitude"] - 5e4) <= 0.02 * 5e4 and abs(v["params"]["frequency"] - 37.0) <= 0.01, v
    assert rep["detection_limits"]["supply_pressure_ripple"]["amplitude_pa"]["25"] > 5e4  # the chambers could not
    written = yaml.safe_load(text)["/**"]["ros__parameters"]
    assert written["supply_ripple_amplitude"] == pytest.approx(v["params"]["amplitude"])
    assert written["supply_ripple_frequency"] == pytest.approx(v["params"]["frequency"])


def test_droop_is_measured_on_p_s(reports):
    # the droop multiplies the flow Cv |x_v| sqrt(Ps - p) of the recalibrated Cv (fitted to 10 % off
    # here): measured 5.3e9 for 5e9
    v = reports["droop"][0]["verdict"]
    assert v["effect"] == "supply_pressure_drop", v["statement"]
    assert abs(v["params"]["supply_droop"] - 5e9) <= 0.15 * 5e9, v["params"]


def test_clean_recording_with_p_s_gives_none(reports):
    rep = reports["clean"][0]
    assert rep["verdict"]["effect"] == "none", rep["verdict"]["statement"]
    sup = rep["supply"]
    assert sup["named"] is None and all(c["heldout_chi2_gain"] < 100 for c in sup["candidates"]), sup["candidates"]
    assert abs(sup["level"]["fitted"] - sup["level"]["nominal"]) < 1e3  # the supply's level, to < 0.1 %


def test_mains_hum_on_p_s_alone_is_not_a_pump_ripple():
    """900 Pa at 59.97 Hz on p_s only (the chamber sensors without hum): found as p_s's own hum, never
    named a supply ripple."""
    import numpy as np

    from hydraulic_ros.diagnose.engine import diagnose
    from hydraulic_ros.diagnose.generator import generate, model_off
    from hydraulic_ros.model.parameters import load_parameters
    p = load_parameters()
    rec = generate(None, duration=DURATION, seed=45, controller="p", params=model_off(p, 0.1, 45),
                   supply_sensor=True)
    rec.p_s = rec.p_s + 900.0 * np.sin(2 * np.pi * 59.97 * rec.t + 0.3)
    rep = diagnose(rec, p, log=lambda m: None).to_json()
    assert rep["verdict"]["effect"] == "none", rep["verdict"]["statement"]
    assert all(c["heldout_chi2_gain"] < 100 for c in rep["supply"]["candidates"]), rep["supply"]["candidates"]

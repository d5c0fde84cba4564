"""Identification: valve FRF (thesis 3.2.1, table A.1) and piston gain (3.2.2, 3.3, table A.2)."""
import json

import numpy as np
import pytest

from hydraulic_ros.cli.identify import main
from hydraulic_ros.identify import experiments as E
from hydraulic_ros.identify.common import LVDT_VOLTS_PER_METRE
from hydraulic_ros.identify.piston_gain import identify_piston_gain
from hydraulic_ros.identify.valve_frf import identify_valve_frf
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.recording import read_thesis_table, write_recording_csv


def test_table_a1_valve_constants():
    """docs/guide/tools.md (hydraulic-identify): tau 0.51 ms, tau_d 0.515 ms, -3 dB bandwidth 304.5 Hz, eq. 3.3 fits 5.9x better
    than eq. 3.2. Fixed data (the thesis' table), no seeds: each at its printed precision (half a unit
    of the last digit; measured 0.5098 ms, 0.5151 ms, 304.51 Hz, 5.89x)."""
    r = identify_valve_frf(read_thesis_table("A1"))
    tau, tau_d = r.estimates["tau"].value, r.estimates["tau_d"].value
    assert abs(tau - 0.51e-3) <= 0.005e-3, tau
    assert abs(tau_d - 0.515e-3) <= 0.0005e-3, tau_d
    assert abs(r.estimates["bandwidth_hz"].value - 304.5) <= 0.05, r.estimates["bandwidth_hz"].value
    assert np.isfinite(r.estimates["tau"].stderr) and r.estimates["tau"].stderr < 0.2 * tau
    # eq. 3.3 fits better than eq. 3.2, by the README's factor
    assert r.details["better_model"].startswith("first order + delay")
    assert abs(r.details["residual_ratio"] - 5.9) <= 0.05, r.details["residual_ratio"]
    assert any("5 V" in n for n in r.notes)


def test_valve_frf_cli_writes_loadable_yaml(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["valve-frf", "thesis:A1", "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    want = identify_valve_frf(read_thesis_table("A1")).estimates
    assert d["tau"] == pytest.approx(want["tau"].value, rel=1e-9) and d["bandwidth_hz"] == pytest.approx(
        want["bandwidth_hz"].value, rel=1e-9)
    p = load_parameters(str(out / "valve-frf.yaml"))
    assert p["tau"] == pytest.approx(d["tau"]) and p["beta"] == load_parameters()["beta"]
    assert (out / "valve-frf.png").stat().st_size > 1000


def test_table_a2_piston_gain():
    r = identify_piston_gain([read_thesis_table("A2")])
    # thesis reads 0.2 off the asymptote; the least-squares -20 dB/dec line through the 7 rows gives 0.23
    assert 0.17 < r.estimates["K"].value < 0.26


def test_piston_gain_step_and_pulse_recordings(tmp_path, capsys):
    p = load_parameters()
    step = E.simulate_recording(p, E.step_command(8.0, 1.2), initial_position=0.02, seed=3, source="step")
    pulse = E.simulate_recording(p, E.pulse_command(8.0, 0.4, 1.5), initial_position=0.02, seed=4, source="pulse")
    r = identify_piston_gain([], [step, pulse])
    k_step, k_pulse = r.estimates["K_1"].value, r.estimates["K_2"].value
    v_true = np.mean(step.truth["v_p"][-300:])
    assert k_step == pytest.approx(v_true * LVDT_VOLTS_PER_METRE / 8.0, rel=0.02)
    dx_pulse = pulse.truth["x_p"][-1] - pulse.truth["x_p"][0]
    assert k_pulse == pytest.approx(dx_pulse * LVDT_VOLTS_PER_METRE / (8.0 * 0.4), rel=0.02)
    assert 0.15 < k_step < 0.3 and 0.1 < k_pulse < 0.3
    f1, f2 = tmp_path / "step.csv", tmp_path / "pulse.csv"
    write_recording_csv(step, f1)
    write_recording_csv(pulse, f2)
    assert main(["piston-gain", str(f1), str(f2), "thesis:A2", "--out", str(tmp_path / "o")]) == 0
    assert "91.86 V/m" in capsys.readouterr().out

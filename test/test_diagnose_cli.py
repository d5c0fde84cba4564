"""``hydraulic-diagnose`` CLI: a live-graph-like recording (gzip, timestamp jitter, lost samples, mains
hum) read, regularised and diagnosed, with --write-params; the Bode case; bad input (one line, exit 2,
nothing written)."""
import gzip
import json

import numpy as np
import pytest
import yaml

from hydraulic_ros.cli.diagnose import main
from hydraulic_ros.diagnose.generator import generate
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.recording import Recording, thesis_table_path, write_recording_csv


@pytest.fixture(scope="module")
def rec():
    return generate({"valve_null_bias": 0.1}, duration=12.0, seed=5, controller="p", hum=1000.0)


def _csv(tmp_path, rec, edit=None, name="r.csv"):
    p = tmp_path / name
    write_recording_csv(rec, p)
    if edit:
        p.write_text(edit(p.read_text()))
    return p


def test_live_recording_with_jitter_lost_samples_and_hum(tmp_path, rec, capsys):
    """Stamps jittering by 0.1 ms, 3 + 2 + 4 samples lost, gzip-compressed, 1 kPa of 60 Hz hum on both
    pressures: the report counts the lost samples (interpolated), finds the hum as a sensor artefact,
    still names the null bias (within 30 %), and --write-params writes a parameter file that loads,
    with the bias and the recalibration."""
    rng = np.random.default_rng(1)
    keep = np.ones(rec.n, bool)
    for a, k in ((2000, 3), (5000, 2), (9000, 4)):
        keep[a:a + k] = False
    cols = {c: v[keep] for c, v in rec.to_columns().items()}
    cols["t"] = cols["t"] + rng.uniform(-1e-4, 1e-4, cols["t"].size)
    plain = _csv(tmp_path, Recording(**cols), name="live.csv")
    gz = tmp_path / "live.csv.gz"
    gz.write_bytes(gzip.compress(plain.read_bytes()))
    out, yml = tmp_path / "out", tmp_path / "fitted.yaml"
    assert main([str(gz), "--out", str(out), "--write-params", str(yml)]) == 0
    rep = json.loads((out / "report.json").read_text())
    s = rep["recording"]["sampling"]
    assert s["lost_samples"] == 9 and s["interpolated_gaps"] == 3 and s["long_gaps"] == []
    assert 2e-5 < s["jitter_rms_s"] < 1e-4
    hum = rep["sensor_artefacts"]["mains_hum"]
    assert set(hum) == {"p1", "p2"} and all(abs(h["amplitude_pa"] - 1000) < 200 for h in hum.values())
    v = rep["verdict"]
    assert v["effect"] == "valve_null_bias" and abs(v["params"]["bias"] - 0.1) <= 0.03, v["statement"]
    for k in ("validation", "calibration", "baseline", "mismatch", "candidates", "verdict", "improved"):
        assert k in rep
    assert (out / "summary.md").is_file() and (out / "residuals.png").is_file() and (out / "heldout.png").is_file()
    assert "9 lost samples interpolated" in (out / "summary.md").read_text()
    p = load_parameters(str(yml))
    assert abs(p["valve_null_bias"] - 0.1) <= 0.03
    assert p["beta"] == pytest.approx(rep["parameters"]["plant"]["beta"])
    raw = yaml.safe_load(yml.read_text())["/**"]["ros__parameters"]
    assert isinstance(raw["leakage_coefficient"], float) and isinstance(raw["mains_hum_p1_amplitude"], float)
    err = capsys.readouterr().err
    assert "diagnose:" in err and "interpolated 9 lost samples" in err


def test_long_gap_uses_the_longest_piece(tmp_path, rec):
    keep = np.ones(rec.n, bool)
    keep[1500:1600] = False  # 100 ms lost: split, the 10.4 s after it are kept
    p = _csv(tmp_path, Recording(**{c: v[keep] for c, v in rec.to_columns().items()}))
    out = tmp_path / "out"
    assert main([str(p), "--out", str(out), "--no-plots"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["recording"]["sampling"]["kept_piece"][0] == pytest.approx(1.6, abs=1e-6)
    assert any("split the recording into 2 pieces" in w for w in rep["recording"]["warnings"])


def test_bode_first_order_finds_delay(tmp_path):
    out = tmp_path / "bode"
    assert main(["--bode", thesis_table_path("A1"), "--valve-model", "first-order", "--out", str(out)]) == 0
    rep = json.loads((out / "report.json").read_text())
    v = rep["verdict"]
    assert v["effect"] == "valve_transport_delay"
    assert abs(v["params"]["delay"] - 5e-4) <= 0.3 * 5e-4
    assert rep["mismatch"][0]["channel"] == "phase_deg" and rep["mismatch"][0]["regime"] == "high frequencies"
    assert rep["improved"]["fit"]["phase_deg"] < 0.7 * rep["baseline"]["fit"]["phase_deg"]
    assert (out / "bode.png").is_file()


def _bad_cases(rec):
    return {
        "missing_column": lambda t: t.replace(",p2", ",p2x", 1),
        "misspelled": lambda t: t.replace(",x_p,", ",xp,", 1),
        "nan": lambda t: "\n".join(l if i != 50 else ",".join(["nan"] + l.split(",")[1:])
                                   for i, l in enumerate(t.splitlines())) + "\n",
        "jitter": lambda t: "\n".join(l if i != 60 else ",".join(["0.0582"] + l.split(",")[1:])
                                      for i, l in enumerate(t.splitlines())) + "\n",
    }


@pytest.mark.parametrize("case", ["missing_column", "misspelled", "nan", "jitter", "bar", "mm", "short", "params",
                                  "write_params_folder"])
def test_bad_input_one_line_nothing_written(tmp_path, rec, capsys, case):
    edits = _bad_cases(rec)
    short = generate(None, duration=2.0, seed=1)
    args = []
    if case in edits:
        p = _csv(tmp_path, rec, edits[case])
    elif case == "bar":
        r = generate(None, duration=5.0, seed=1)
        r.p1, r.p2 = r.p1 / 1e5, r.p2 / 1e5
        p = _csv(tmp_path, r)
    elif case == "mm":
        r = generate(None, duration=5.0, seed=1)
        r.x_p = r.x_p * 1e3
        p = _csv(tmp_path, r)
    elif case == "short":
        p = _csv(tmp_path, short)
    elif case == "params":
        p = _csv(tmp_path, short)
        bad = tmp_path / "bad.yaml"
        bad.write_text("/**:\n  ros__parameters:\n    beta: -1.0\n")
        args = ["--params", str(bad)]
    else:
        p = _csv(tmp_path, short)
        args = ["--write-params", str(tmp_path)]
    out = tmp_path / "out"
    capsys.readouterr()
    code = main([str(p), "--out", str(out)] + args)
    err = capsys.readouterr().err.strip()
    assert code == 2
    lines = [l for l in err.splitlines() if "warning" not in l]
    assert len(lines) == 1 and lines[0].startswith("hydraulic-diagnose: error:"), err
    assert not out.exists()


@pytest.mark.parametrize("argv", [["false-alarms", "--count", "0"], ["false-alarms", "--duration", "-1"]])
def test_false_alarm_study_refuses_bad_input_in_one_line(capsys, argv):
    from hydraulic_ros.cli.bench import main as bench_main
    assert bench_main(argv) == 2
    lines = [l for l in capsys.readouterr().err.strip().splitlines() if "warning" not in l]
    assert len(lines) == 1 and lines[0].startswith("hydraulic-bench: error:"), lines


def test_false_alarm_study_counts_verdicts_on_clean_recordings():
    """Two clean generator recordings (model 0 and 5 % off), one worker: both ``none``, the rate 0."""
    from hydraulic_ros.cli.bench_diagnose import run_false_alarm_study
    res = run_false_alarm_study(count=2, first_seed=300, duration=8.0, workers=1, log=lambda m: None)
    assert [c["verdict"] for c in res["cases"]] == ["none", "none"] and res["rate"] == 0.0, res["cases"]
    assert [c["model_off"] for c in res["cases"]] == [0.0, 0.05]
    assert res["max_candidate_gain"] < res["significant_gain"]

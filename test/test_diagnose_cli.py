"""``hydraulic-diagnose`` CLI: full run, Bode case, bad input (one line, exit 2, nothing written)."""
import json
import os

import numpy as np
import pytest

from hydraulic_ros.cli.diagnose import main
from hydraulic_ros.diagnose.generator import generate
from hydraulic_ros.recording import thesis_table_path, write_recording_csv


@pytest.fixture(scope="module")
def rec():
    return generate({"valve_transport_delay": 1e-3}, kind="closed", seed=3, duration=8.0)


def _csv(tmp_path, rec, edit=None, name="r.csv"):
    p = tmp_path / name
    write_recording_csv(rec, p)
    if edit:
        p.write_text(edit(p.read_text()))
    return p


def test_full_run_writes_report(tmp_path, rec, capsys):
    out = tmp_path / "out"
    assert main([str(_csv(tmp_path, rec)), "--out", str(out)]) == 0
    rep = json.loads((out / "report.json").read_text())
    for k in ("validation", "baseline", "mismatch", "candidates", "verdict", "improved"):
        assert k in rep
    assert rep["verdict"]["effect"] == "valve_transport_delay"
    from hydraulic_ros.diagnose.effects import SHIPPED
    assert {c["effect"] for c in rep["candidates"]} == set(SHIPPED)
    for c in rep["candidates"]:
        assert set(c["whiteness"]) == {"x_p", "p1", "p2", "x_v"}
        assert "ljung_box_p" in c["whiteness"]["x_v"]["one_step"] and "max_xcorr_u" in c["whiteness"]["x_v"]["one_step"]
    assert (out / "summary.md").is_file() and (out / "residuals.png").is_file() and (out / "heldout.png").is_file()
    assert "diagnose:" in capsys.readouterr().err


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
    short = generate(None, kind="open", seed=1, duration=2.0)
    return {
        "missing_column": lambda t: t.replace(",p2", ",p2x", 1),
        "misspelled": lambda t: t.replace(",x_p,", ",xp,", 1),
        "nan": lambda t: "\n".join(l if i != 50 else ",".join(["nan"] + l.split(",")[1:]) for i, l in enumerate(t.splitlines())) + "\n",
        "gap": lambda t: "\n".join(l for i, l in enumerate(t.splitlines()) if not 100 < i < 200) + "\n",
    }, short


@pytest.mark.parametrize("case", ["missing_column", "misspelled", "nan", "gap", "bar", "mm", "short", "params"])
def test_bad_input_one_line_nothing_written(tmp_path, rec, capsys, case):
    edits, short = _bad_cases(rec)
    args = []
    if case in edits:
        p = _csv(tmp_path, rec, edits[case])
    elif case == "bar":
        r = generate(None, kind="open", seed=1, duration=5.0)
        r.p1, r.p2 = r.p1 / 1e5, r.p2 / 1e5
        p = _csv(tmp_path, r)
    elif case == "mm":
        r = generate(None, kind="open", seed=1, duration=5.0)
        r.x_p = r.x_p * 1e3
        p = _csv(tmp_path, r)
    elif case == "short":
        p = _csv(tmp_path, short)
    else:
        p = _csv(tmp_path, short)
        bad = tmp_path / "bad.yaml"
        bad.write_text("/**:\n  ros__parameters:\n    beta: -1.0\n")
        args = ["--params", str(bad)]
    out = tmp_path / "out"
    capsys.readouterr()
    code = main([str(p), "--out", str(out)] + args)
    err = capsys.readouterr().err.strip()
    assert code != 0
    assert len(err.splitlines()) == 1 and err, err
    assert not out.exists()

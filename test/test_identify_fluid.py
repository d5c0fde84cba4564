"""Identification: bulk modulus and valve coefficient (thesis 3.5, eq. 3.28-3.29)."""
import pytest

from hydraulic_ros.cli.identify import main
from hydraulic_ros.identify import experiments as E
from hydraulic_ros.identify.bulk_modulus import identify_bulk_modulus
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.recording import write_recording_csv


@pytest.fixture(scope="module")
def sines():
    p = load_parameters()
    shapes = [(3.0, 0.5), (6.0, 1.0)]  # amplitude V, frequency Hz
    return p, [E.simulate_recording(p, E.sine_command(a, f, 6.0), initial_position=0.03, seed=10 + i,
                                    source=f"sine-{a:g}V-{f:g}Hz") for i, (a, f) in enumerate(shapes)]


def test_beta_cv_within_5_percent(sines):
    p, recs = sines
    r = identify_bulk_modulus(recs, p)
    assert r.estimates["beta"].value == pytest.approx(p["beta"], rel=0.05)
    assert r.estimates["Cv"].value == pytest.approx(p["Cv"], rel=0.05)
    assert r.estimates["beta"].stderr > 0


def test_bulk_modulus_cli(sines, tmp_path, capsys):
    p, recs = sines
    files = []
    for i, rec in enumerate(recs):
        f = tmp_path / f"s{i}.csv"
        write_recording_csv(rec, f)
        files.append(str(f))
    out = tmp_path / "out"
    assert main(["bulk-modulus", *files, "--out", str(out)]) == 0
    assert "Savitzky-Golay" in capsys.readouterr().out
    q = load_parameters(str(out / "bulk-modulus.yaml"))
    assert q["beta"] == pytest.approx(p["beta"], rel=0.05) and q["Cv"] == pytest.approx(p["Cv"], rel=0.05)


def test_bulk_modulus_from_rosbag2(sines, tmp_path, capsys):
    """The same experiment from rosbag2 recordings of the graph's topics (rosbags, no ROS)."""
    from hydraulic_ros.recording import write_rosbag

    p, recs = sines
    bags = []
    for i, rec in enumerate(recs):
        d = tmp_path / f"bag{i}"
        write_rosbag(rec, str(d))
        bags.append(str(d))
    out = tmp_path / "out"
    assert main(["bulk-modulus", *bags, "--out", str(out), "--json"]) == 0
    import json

    est = json.loads(capsys.readouterr().out)
    assert est["beta"] == pytest.approx(p["beta"], rel=0.05) and est["Cv"] == pytest.approx(p["Cv"], rel=0.05)

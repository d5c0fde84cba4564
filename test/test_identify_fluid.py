"""Identification: bulk modulus and valve coefficient (thesis 3.5, eq. 3.28-3.29).

Not an inverse crime: the true plant's beta is 20 % and Cv 10 % off the base parameters the tool
is given, the recordings pass 16-bit ADCs and the simulator runs at 8 initial substeps per sample
(the tool itself never simulates: eq. 3.27 by least squares on Savitzky-Golay derivatives).

Accuracy (docs/guide/tools.md; docs/results/accuracy.md): the ten noise seeds 10, 20, .., 100 of
``hydraulic-bench identify-sweep --json`` gave beta -0.64 .. +0.27 % (worst seed 30; mean -0.13 %,
sd 0.35 %) and Cv -0.04 .. +0.35 % (worst seed 70; mean +0.09 %, sd 0.16 %). The tolerances are
those seeds' three-sigma bounds, max |mean +- 3 sd|, rounded up: beta 1.2 %, Cv 0.6 % (the old
claim "within 0.5 %" failed on three of the ten seeds for beta). The suite runs the same ten
seeds; each run is ~1 s.
"""
import json

import pytest

from hydraulic_ros.cli.bench_accuracy import fluid_recordings, fluid_run, seed_range
from hydraulic_ros.cli.identify import main
from hydraulic_ros.identify.bulk_modulus import identify_bulk_modulus
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.recording import write_recording_csv

TOLERANCE = {"beta": 0.012, "Cv": 0.006}  # three-sigma bounds of the ten seeds (module doc)
SEEDS = seed_range("fluid", 10)


@pytest.fixture(scope="module")
def runs():
    return {s: fluid_run(s) for s in SEEDS}


@pytest.mark.parametrize("name", ["beta", "Cv"])
def test_beta_cv_within_the_claim_on_every_seed(runs, name):
    errors = {s: r[name] for s, r in runs.items()}
    worst = max(errors, key=lambda s: abs(errors[s]))
    assert abs(errors[worst]) <= TOLERANCE[name], (name, worst, errors)


@pytest.fixture(scope="module")
def sines():
    """One seed's recordings (the sweep's first) for the CLI and rosbag2 paths, and the library's result."""
    base, _, recs = fluid_recordings(SEEDS[0])
    r = identify_bulk_modulus(recs, base)
    return recs, {n: r.estimates[n].value for n in ("beta", "Cv")}


def test_bulk_modulus_cli(sines, tmp_path, capsys):
    """The CLI on CSV files writes what the library computes in memory (to CSV's and YAML's precision)."""
    recs, want = sines
    files = []
    for i, rec in enumerate(recs):
        f = tmp_path / f"s{i}.csv"
        write_recording_csv(rec, f)
        files.append(str(f))
    out = tmp_path / "out"
    assert main(["bulk-modulus", *files, "--out", str(out)]) == 0
    assert "Savitzky-Golay" in capsys.readouterr().out
    q = load_parameters(str(out / "bulk-modulus.yaml"))
    assert q["beta"] == pytest.approx(want["beta"], rel=1e-5) and q["Cv"] == pytest.approx(want["Cv"], rel=1e-5)


def test_bulk_modulus_from_rosbag2(sines, tmp_path, capsys):
    """The same experiment from rosbag2 recordings of the graph's topics (rosbags, no ROS)."""
    from hydraulic_ros.recording import write_rosbag

    recs, want = sines
    bags = []
    for i, rec in enumerate(recs):
        d = tmp_path / f"bag{i}"
        write_rosbag(rec, str(d))
        bags.append(str(d))
    out = tmp_path / "out"
    assert main(["bulk-modulus", *bags, "--out", str(out), "--json"]) == 0
    est = json.loads(capsys.readouterr().out)
    assert est["beta"] == pytest.approx(want["beta"], rel=1e-5) and est["Cv"] == pytest.approx(want["Cv"], rel=1e-5)

"""Identification: static friction map (5.2.2), stiction (5.2.1), dynamic friction (5.3).

Synthetic plants (simulator + SensorModel.typical(), seeded):

- friction map: the thesis' static friction (table 5.1) with sigma0 = 1e6 N/m,
  sigma1 = 300 N s/m (passive, < alpha2 alpha0/alpha1 = 445) and beta = 2e7 Pa.
  With the default sigma0 = 4e4 N/m the bristles need ~30 mm of travel to
  saturate (g/sigma0 = 6.8 mm), so slow steps never reach the static map, and
  the soft default oil column (beta = 1.8e6 Pa) stick-slips from 2 to 6 V.
- stick-slip: sigma1 = 3e3 N s/m on the same plant: the steps between ~4 and
  9 mm/s stick-slip; they must be detected, reported and excluded.
- stiction, dynamic friction: the default plant.
"""
import numpy as np
import pytest

from hydraulic_ros.cli.identify import main
from hydraulic_ros.identify import experiments as E
from hydraulic_ros.identify.friction_dynamic import identify_friction_dynamic
from hydraulic_ros.identify.friction_map import find_segments, identify_friction_map
from hydraulic_ros.identify.stiction import identify_stiction
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.recording import write_recording_csv

AMPS = [0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 8.0, 10.0]


@pytest.fixture(scope="module")
def map_plant():
    return load_parameters().replace(sigma0=1e6, sigma1=300.0, beta=2e7)


@pytest.fixture(scope="module")
def step_set(map_plant):
    return E.friction_step_set(map_plant, AMPS, seed=100)


def test_friction_map_within_5_percent(map_plant, step_set):
    r = identify_friction_map(step_set, map_plant)
    for name in ("alpha0", "alpha1", "alpha2", "v_s"):
        assert r.estimates[name].value == pytest.approx(map_plant[name], rel=0.05), name
        assert 0 < r.estimates[name].stderr < 0.05 * map_plant[name]
    v = np.array([s["velocity"] for s in r.details["segments"] if s["kind"] == "steady"])
    assert np.sum(v < map_plant["v_s"]) >= 3 and np.sum(v > map_plant["v_s"]) >= 3


def test_stick_slip_detected_and_excluded(map_plant):
    plant = map_plant.replace(sigma1=3e3)
    recs = E.friction_step_set(plant, AMPS, seed=200)
    segs = [s for r in recs for s in find_segments(r, plant)]
    slips = [s for s in segs if s.kind == "stick-slip"]
    assert len(slips) >= 2
    # the stick-slip windows lie near/above the Stribeck velocity on average, with jerky motion
    assert all(2e-3 < s.velocity < 2e-2 for s in slips)
    r = identify_friction_map(recs, plant)
    assert r.details["n_stick_slip"] == len(slips)
    assert any("stick-slip" in n and "excluded" in n for n in r.notes)
    steady_u = {s["u"] for s in r.details["segments"] if s["kind"] == "steady"}
    assert not steady_u & {s.u for s in slips}
    # without the jerky windows the map is still found
    assert r.estimates["alpha0"].value == pytest.approx(plant["alpha0"], rel=0.1)


def test_friction_map_cli(map_plant, step_set, tmp_path, capsys):
    files = []
    for i, rec in enumerate(step_set):
        f = tmp_path / f"step{i}.csv"
        write_recording_csv(rec, f)
        files.append(str(f))
    base = tmp_path / "base.yaml"
    from hydraulic_ros.model.parameters import write_parameter_file
    write_parameter_file(str(base), map_plant.replace(alpha0=50.0, alpha1=100.0).to_dict())
    out = tmp_path / "out"
    assert main(["friction-map", *files, "--params", str(base), "--out", str(out), "--json"]) == 0
    import json
    d = json.loads(capsys.readouterr().out)
    assert d["alpha0"] == pytest.approx(89.0, rel=0.05) and "stiction_N" in d
    q = load_parameters(str(out / "friction-map.yaml"))
    assert q["alpha1"] == pytest.approx(184.0, rel=0.05) and q["sigma0"] == 1e6
    assert (out / "friction-map.png").is_file()


@pytest.fixture(scope="module")
def ramps():
    p = load_parameters()
    return p, [E.simulate_recording(p, E.ramp_command(0.3, 8.0), initial_position=x0, seed=300 + i,
                                    source=f"ramp-{x0 * 1e3:g}mm") for i, x0 in enumerate([0.005, 0.05])]


def test_stiction_per_start_position(ramps):
    p, recs = ramps
    r = identify_stiction(recs, p)
    assert "stiction_1_N" in r.estimates and "stiction_2_N" in r.estimates
    # breakaway = alpha0 + alpha1 reduced by the creep velocity's Stribeck drop, raised by sigma1 z'
    assert 0.8 * 273 < r.estimates["stiction_N"].value < 1.2 * 273


def test_sigma0_within_20_percent(ramps):
    p, recs = ramps
    base = p.replace(sigma0=1e5, sigma1=3e3)  # wrong start values
    r = identify_friction_dynamic(recs, base)
    assert r.estimates["sigma0"].value == pytest.approx(p["sigma0"], rel=0.2)
    assert r.estimates["sigma0_first_guess"].value == pytest.approx(p["sigma0"], rel=0.3)

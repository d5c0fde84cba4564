"""``hydraulic-identify friction-map`` on a stick-slipping rig (issue 11).

- the shared friction-steps set (22 open-loop valve steps from an implementation that is not the
  project's, ../shared/recordings/friction-steps, truth.json): every parameter at the README's
  figure, the 95 % intervals, every segment labelled with its reason;
- the project's own simulator with the defaults' friction (the thesis rig, which stick-slips),
  integrated with n_sub = 4 and 16-bit sensors, the tool's nominal parameters off, over noise seeds;
- recordings that cannot determine the Stribeck part: reported unidentified, not a number.

Tolerances (docs/results/accuracy.md, ``hydraulic-bench identify-sweep --json``):

- shared set and its steady sliding alone: fixed data (one noise realisation, no seeds), so the
  tolerance is the README's stated error (one decimal, in %) plus 0.1 % (its rounding, 0.05 %,
  and 0.05 % for the optimiser's floating point). Measured: alpha0 -0.24, alpha1 -0.61, alpha2
  +1.19, v_s +2.13, sigma0 +0.22, sigma1 -0.33, stiction -0.50 %; steady sliding alone alpha0
  -0.23, alpha2 +1.18 %.
- own simulator: the ten seeds 500, 600, .., 1400 of the sweep; the tolerance is each parameter's
  three-sigma bound over them (max |mean +- 3 sd|, rounded up to 0.1 %); the worst seed in
  brackets: alpha0 0.5 % (-0.32 %, seed 1300), alpha1 0.8 % (-0.62 %, 600), alpha2 2.6 % (+1.70 %,
  1300), v_s 2.8 % (+2.19 %, 500), sigma0 0.7 % (+0.52 %, 600), sigma1 0.9 % (-0.74 %, 1200),
  stiction 0.6 % (-0.49 %, 1100). The suite runs the first five (~6 s each); every seed's 95 %
  intervals hold the truth.
"""
import contextlib
import io
import json

import numpy as np
import pytest
from shared_data import shared_recordings

from hydraulic_ros.cli.bench_accuracy import FAST_STEPS, friction_own_run, seed_range, steady_parts
from hydraulic_ros.cli.identify import main
from hydraulic_ros.identify.friction_map import identify_friction_map
from hydraulic_ros.identify.friction_segments import LABELS, PRESLIDING_MULTIPLE
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.recording import Recording, read_recording, write_recording_csv

NAMES = ("alpha0", "alpha1", "alpha2", "v_s", "sigma0", "sigma1")
# shared set: the README's stated error + 0.1 % (module doc)
SHARED_REL = {"alpha0": 0.003, "alpha1": 0.007, "alpha2": 0.013, "v_s": 0.022, "sigma0": 0.003, "sigma1": 0.004,
              "stiction_N": 0.006}
# the shared set's steady sliding alone (README: alpha0 -0.2 %, alpha2 +1.2 %)
STEADY_REL = {"alpha0": 0.003, "alpha2": 0.013}
# own simulator: three-sigma bounds of the ten seeds (module doc)
OWN_REL = {"alpha0": 0.005, "alpha1": 0.008, "alpha2": 0.026, "v_s": 0.028, "sigma0": 0.007, "sigma1": 0.009,
           "stiction_N": 0.006}
OWN_SEEDS = seed_range("friction", 5)


def _cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


def _by_file(segments):
    d = {}
    for s in segments:
        d.setdefault(s["source"].rsplit("/", 1)[-1], []).append(s)
    return d


@pytest.fixture(scope="module")
def friction_steps():
    folder = shared_recordings() / "friction-steps"
    truth = json.loads((folder / "truth.json").read_text())
    return folder, truth


@pytest.fixture(scope="module")
def shared_run(friction_steps, tmp_path_factory):
    folder, _ = friction_steps
    out = tmp_path_factory.mktemp("friction-map")
    rc, stdout, stderr = _cli(["friction-map", str(folder), "--json", "--out", str(out)])
    assert rc == 0, stderr
    return json.loads(stdout), out


def test_shared_set_every_parameter_at_the_readme_figure(friction_steps, shared_run):
    _, truth = friction_steps
    d, _ = shared_run
    truth = {**truth, "stiction_N": truth["alpha0"] + truth["alpha1"]}
    for name in NAMES + ("stiction_N",):
        lo, hi = d["interval_95"][name]
        assert name == "stiction_N" or d["status"][name] == "identified"
        assert lo < d[name] < hi and lo <= truth[name] <= hi, (name, lo, truth[name], hi)
        assert abs(d[name] / truth[name] - 1) <= SHARED_REL[name], (name, d[name], truth[name])


def test_shared_set_segments_labelled_with_reasons(friction_steps, shared_run):
    folder, truth = friction_steps
    d, out = shared_run
    segs = d["details"]["segments"]
    assert all(s["label"] in LABELS and len(s["reason"]) > 20 for s in segs)
    by = _by_file(segs)
    assert len(by) == 22
    d_ps = d["details"]["presliding_distance_m"]
    assert d_ps == pytest.approx((truth["alpha0"] + truth["alpha1"]) / truth["sigma0"], rel=0.05)
    for name, ss in by.items():
        u = max((s["u"] for s in ss), key=abs)
        labels = {s["label"] for s in ss}
        if abs(u) <= 0.8:      # creeps 2-11 mm in 8 s (< 3 pre-sliding distances): never steady sliding
            assert labels <= {"at rest", "pre-sliding"}, (name, labels)
        elif abs(u) <= 2.4:    # stick-slip (README: about 0.6 to 3 V; at 0.8 V the first slip comes after 8 s)
            assert "stick-slip" in labels and "steady" not in labels, (name, labels)
        elif abs(u) >= 7.0:    # the only steady sliding
            assert "steady" in labels, (name, labels)
    for s in segs:
        if s["label"] == "steady":
            assert s["travel"] >= PRESLIDING_MULTIPLE * d_ps and abs(s["velocity"]) > 10e-3
            assert all(abs(b[2]) > 10e-3 for b in s["blocks"])
    assert (out / "friction-map.png").stat().st_size > 10000
    q = load_parameters(str(out / "friction-map.yaml"))
    assert q["alpha1"] == pytest.approx(d["alpha1"]) and q["sigma0"] == pytest.approx(d["sigma0"])


@pytest.mark.parametrize("seed", OWN_SEEDS)
def test_own_simulator_thesis_rig_with_nominal_parameters_off(seed):
    """22 valve steps on the thesis rig (n_sub 4, 16-bit ADCs), the tool's start friction 20-50 % off
    and beta, Cv 10 % off: every parameter identified within its three-sigma bound, its 95 %
    interval holding the truth."""
    r = friction_own_run(seed)
    counts = r["segment_counts"]
    assert counts["pre-sliding"] >= 10 and counts["stick-slip"] >= 6 and counts["steady"] >= 2
    for name, tol in OWN_REL.items():
        assert abs(r["rel"][name]) <= tol, (name, seed, r["rel"][name])
        assert r["covered"][name] is True, (name, seed)


def test_steady_sliding_only_leaves_stribeck_and_bristles_unidentified(friction_steps, tmp_path):
    folder, truth = friction_steps
    files = []
    for i, rec in enumerate(steady_parts(str(folder), FAST_STEPS)):
        f = tmp_path / f"fast{i}.csv"
        write_recording_csv(rec, f)
        files.append(str(f))
    rc, text, err = _cli(["friction-map", *files, "--out", str(tmp_path / "txt")])
    assert rc == 0, err
    for name in ("alpha1", "v_s", "sigma0", "sigma1", "stiction_N"):
        line = next(ln for ln in text.splitlines() if ln.strip().startswith(name + " ="))
        assert line.strip().startswith(f"{name} = unidentified (") and "would be determined by" in line, line
    d = json.loads((tmp_path / "txt" / "friction-map.json").read_text())  # what --json prints
    for name in ("alpha1", "v_s", "sigma0", "sigma1", "stiction_N"):
        assert d[name] is None and d["status"][name] == "unidentified"
        assert d["unidentified"][name]["reason"] and d["unidentified"][name]["experiment"]
        assert name not in d["interval_95"]
    assert "no creep or stick-slip" in d["unidentified"]["alpha1"]["reason"]
    assert "0.2-3 V" in d["unidentified"]["v_s"]["experiment"]
    for name, tol in STEADY_REL.items():  # steady sliding at 14-23 mm/s still pins these
        assert abs(d[name] / truth[name] - 1) <= tol, (name, d[name], truth[name])
    q = load_parameters(str(tmp_path / "txt" / "friction-map.yaml"))
    base = load_parameters()
    assert q["alpha1"] == base["alpha1"] and q["sigma0"] == base["sigma0"]  # never overwritten by a guess


def test_high_velocity_steps_with_breakaway_do_not_give_alpha1(friction_steps):
    folder, truth = friction_steps
    recs = [read_recording(str(folder / n)) for n in FAST_STEPS]
    r = identify_friction_map(recs, load_parameters())
    assert not r.estimates["alpha1"].identified and not r.estimates["stiction_N"].identified
    assert np.isnan(r.estimates["alpha1"].value)
    for name in NAMES:  # what the breakaway transients do determine comes with an interval that holds
        e = r.estimates[name]
        if e.identified:
            assert e.interval[0] <= truth[name] <= e.interval[1], name


def test_bad_input_one_line(friction_steps, tmp_path):
    folder, _ = friction_steps
    empty = tmp_path / "empty"
    empty.mkdir()
    rc, out, err = _cli(["friction-map", str(empty), "--out", str(tmp_path / "o")])
    assert rc == 2 and err.count("\n") == 1 and "holds no recording" in err and out == ""
    p = load_parameters().to_dict()
    p["sigma0"] = -4.0
    from hydraulic_ros.model.parameters import write_parameter_file
    bad = tmp_path / "bad.yaml"
    write_parameter_file(str(bad), p)
    rc, out, err = _cli(["friction-map", str(folder / FAST_STEPS[0]), "--params", str(bad), "--out", str(tmp_path / "o")])
    assert rc == 2 and err.count("\n") == 1 and "sigma0" in err and "allowed" in err and str(bad) in err
    rec = read_recording(str(folder / FAST_STEPS[0]))
    still = Recording(t=rec.t, u=np.zeros_like(rec.u), x_v=rec.x_v, x_p=rec.x_p, p1=rec.p1, p2=rec.p2)
    f = tmp_path / "zero.csv"
    write_recording_csv(still, f)
    rc, out, err = _cli(["friction-map", str(f), "--out", str(tmp_path / "o")])
    assert rc == 2 and err.count("\n") == 1 and "zero throughout" in err
    assert not (tmp_path / "o").exists()

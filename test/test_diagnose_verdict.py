"""The verdict rules on their own (rows as the engine makes them), and the unexplained path on a
recording whose effect the restricted catalogue lacks."""
import json

import pytest

from hydraulic_ros.diagnose import effects
from hydraulic_ros.diagnose.result import Candidate
from hydraulic_ros.diagnose.thresholds import SIGNIFICANT_GAIN
from hydraulic_ros.diagnose.verdict import judge

CH = ("x_v", "p1", "p2", "force")


def _stats(ratios, xcorr=0.05):
    return {c: {"block_ratio": r, "xcorr_u": xcorr, "chi2": 0.0, "n": 1000, "rms_over_noise": 1.0}
            for c, r in zip(CH, ratios)}


def _row(name, gain, after, ci=None, size=10.0, variant=0):
    eff = effects.load([name])[0]
    var = eff.variants[variant]
    main = var.params[0]
    return Candidate(effect=name, kind=eff.kind, form=var.label, params={main.name: 1.0},
                     ci95={main.name: list(ci or (main.neutral + 1.0, main.neutral + 2.0))},
                     heldout_chi2_gain=float(gain), effect_size=size, subsystems=list(eff.subsystems),
                     signature=eff.signature, separating_test=eff.separating_test, lookalikes=list(eff.lookalikes),
                     heldout=_stats(after), structure=_stats(after), variant=var, definition=eff)


def _base(ratios):
    return {"stats": _stats(ratios), "structure": _stats(ratios)}


def test_named_when_one_candidate_leaves_white_noise():
    rows = [_row("payload_mass", 5e5, (1, 1, 1, 1.3)), _row("pressure_sensor_offset", 4.9e5, (1, 8.4, 1, 1.3)),
            _row("load_spring", 4.95e5, (1, 1, 1, 19.0))]
    v, chosen = judge(_base((1, 1, 1, 4500)), rows, [])
    assert v.effect == "payload_mass" and chosen is rows[0]
    assert "look-alikes ruled out" in v.statement and "leaves structure in p1" in v.statement


def test_two_explanations_within_the_tie_margin_are_ambiguous_with_the_separating_test():
    rows = [_row("payload_mass", 5.0e5, (1, 1, 1, 1.3)), _row("pressure_sensor_offset", 4.7e5, (1, 1.2, 1, 1.4))]
    v, chosen = judge(_base((1, 1, 1, 4500)), rows, [])
    assert v.effect == "ambiguous" and chosen is None
    assert v.between == ["pressure_sensor_offset", "payload_mass"]  # the sensor artefact first
    assert "Separating test" in v.statement and v.separating_test


def test_a_more_elaborate_rival_that_is_no_better_is_no_tie():
    """Parsimony: a spring (2 parameters) nearly as good as a payload (1) does not make it ambiguous."""
    rows = [_row("payload_mass", 5.0e5, (1, 1, 1, 1.3)), _row("load_spring", 4.99e5, (1, 1, 1, 1.4))]
    v, _ = judge(_base((1, 1, 1, 4500)), rows, [])
    assert v.effect == "payload_mass"


@pytest.mark.parametrize("why,row", [
    ("not significant", _row("valve_deadband", SIGNIFICANT_GAIN - 1, (1, 1, 1, 1))),
    ("neutral inside the interval", _row("valve_deadband", 500, (1, 1, 1, 1), ci=(-0.01, 0.05))),
    ("too small to matter", _row("valve_deadband", 500, (1, 1, 1, 1), size=0.5)),
    ("structure left", _row("valve_deadband", 500, (1, 3.0, 1, 1))),
])
def test_no_explanation_no_name(why, row):
    """Clean baseline: a candidate that fails any test is not named; the verdict is none. With the
    baseline's structure the same candidate gives unexplained, with where and what came closest."""
    v, _ = judge(_base((1, 1, 1, 1)), [row], [])
    assert v.effect == "none", (why, v)


def test_shared_payload_without_force_effects_is_unexplained_where_it_is(tmp_path):
    """b7 (a 3 kg payload) diagnosed with a catalogue of hydraulic and valve effects only: nothing there
    removes a force-balance mismatch, so the verdict is unexplained and says where (force balance,
    time window, regime), never a wrong effect."""
    from shared_data import shared_recordings

    from hydraulic_ros.cli.diagnose import main
    rec = shared_recordings() / "independent" / "b7_payload.csv.gz"
    out = tmp_path / "b7"
    assert main([str(rec), "--out", str(out), "--no-plots", "--effects",
                 "valve_deadband,internal_leakage,valve_null_bias,entrained_air"]) == 0
    v = json.loads((out / "report.json").read_text())["verdict"]
    assert v["effect"] == "unexplained", v["statement"]
    assert v["where"] and v["where"][0]["channel"] == "force" and "force balance" in v["statement"]
    assert v["where"][0]["t_end"] > v["where"][0]["t_start"] and v["where"][0]["regime"]

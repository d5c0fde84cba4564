"""Concealment kinds of issue 5 beyond "closed loop" and "small": an effect confined to one regime,
and an effect beside a second effect with a similar signature (generator = simulator + injected
effects, seeded; fit on the first excitation, validate on the second)."""
import pytest

from hydraulic_ros.diagnose.engine import diagnose
from hydraulic_ros.diagnose.generator import generate
from hydraulic_ros.model.parameters import load_parameters

P = load_parameters()
BASE = ("valve_transport_delay", "internal_leakage")


def _diagnose(effects, names, kind, seed):
    rec = generate(effects, kind=kind, seed=seed, duration=10.0)
    rep, _ = diagnose(rec, P, list(BASE) + [n for n in names if n not in BASE], log=lambda m: None)
    return rep


@pytest.mark.parametrize("width", [0.1, 0.2])
def test_effect_confined_to_one_regime(width):
    """Open loop, validated on a multi-sine on the valve: a spool overlap acts only while |x_v| < width,
    i.e. for a few ms around each zero crossing of the spool; its look-alike valve_asymmetry is a
    candidate too. Verdict names the deadband, width within 30 %, held-out x_p NRMSE >= 30 % better."""
    rep = _diagnose({"valve_deadband": width}, ["valve_deadband", "valve_asymmetry"], "open", seed=3)
    v = rep["verdict"]
    assert v["effect"] == "valve_deadband", v["statement"]
    assert abs(v["params"]["width"] - width) <= 0.3 * width, v["params"]
    b, i = rep["baseline"]["fit"]["x_p"], rep["improved"]["fit"]["x_p"]
    assert (b - i) / b >= 0.30, (b, i)


def test_effect_beside_a_lookalike():
    """Closed loop, internal leakage (2e-11 m^3/(s Pa)) beside a small spool overlap (0.05 V): both make
    the controller hold the spool off zero while the piston holds, and both reduce the held-out x_p
    misfit. The verdict must name the dominant leakage (or say "ambiguous between" the two), with the
    coefficient within 30 % and x_p >= 30 % better; the report lists both as the two best candidates,
    each beating the baseline."""
    rep = _diagnose({"internal_leakage": 2e-11, "valve_deadband": 0.05}, ["valve_deadband"], "closed", seed=3)
    v = rep["verdict"]
    named = {v["effect"], v.get("ambiguous_with")}
    assert "internal_leakage" in named, v["statement"]
    if v["effect"] != "internal_leakage":
        assert named == {"internal_leakage", "valve_deadband"} and "ambiguous between" in v["statement"]
    cand = {c["effect"]: c for c in rep["candidates"]}
    assert abs(cand["internal_leakage"]["params"]["coefficient"] - 2e-11) <= 0.3 * 2e-11
    b, i = rep["baseline"]["fit"]["x_p"], cand["internal_leakage"]["fit"]["x_p"]
    assert (b - i) / b >= 0.30, (b, i)
    best_two = [c["effect"] for c in rep["candidates"][:2]]  # sorted by held-out score
    assert set(best_two) == {"internal_leakage", "valve_deadband"}, best_two
    assert all(cand[n]["bic_gain"] > 0 for n in best_two), [cand[n]["bic_gain"] for n in best_two]

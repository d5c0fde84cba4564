"""Diagnosis proof cases on concealed synthetic data (generator = simulator + injected effect, seeded).

Closed loop: the sliding-mode controller hides the effect from the tracking
error; fit on the step part, validate on the sine part. Each effect at two sizes."""
import numpy as np
import pytest

from hydraulic_ros.diagnose import effects
from hydraulic_ros.diagnose.engine import diagnose
from hydraulic_ros.diagnose.generator import generate
from hydraulic_ros.model.parameters import load_parameters

P = load_parameters()
CHANNEL = {"valve_transport_delay": "x_v", "internal_leakage": "x_p", "sensor_lag": "x_p"}


def _run(effects, kind="closed", seed=2, duration=10.0, names=None):
    rec = generate(effects, kind=kind, seed=seed, duration=duration)
    rep, _ = diagnose(rec, P, names, log=lambda m: None)
    return rep


@pytest.mark.parametrize("name,value,seed", [
    ("valve_transport_delay", 5e-4, 2), ("valve_transport_delay", 2e-3, 3),
    ("internal_leakage", 5e-12, 2), ("internal_leakage", 2e-11, 3),
    ("sensor_lag", 5e-3, 2), ("sensor_lag", 1.5e-2, 2),
])
def test_concealed_effect_found(name, value, seed):
    rep = _run({name: value}, seed=seed)
    v = rep["verdict"]
    assert v["effect"] == name, v["statement"]
    main = [x for k, x in v["params"].items() if k != "channel"][0]
    assert abs(main - value) <= 0.3 * value, (main, value)
    ch = CHANNEL[name]
    b, i = rep["baseline"]["fit"][ch], rep["improved"]["fit"][ch]
    assert (b - i) / b >= 0.30, (ch, b, i)
    assert {c["effect"] for c in rep["candidates"]} == set(effects.SHIPPED)  # every shipped effect tried
    top = [c for c in rep["candidates"] if c["effect"] == name][0]
    for c in rep["candidates"]:  # whiteness per candidate: one-step-ahead innovations and the replay residual
        w = c["whiteness"][ch]
        assert 0.0 <= w["one_step"]["ljung_box_p"] <= 1.0 and 0.0 <= w["one_step"]["max_xcorr_u"] <= 1.0
        assert 0.0 <= w["replay"]["ljung_box_p"] <= 1.0
    assert top["evaluations"] <= 16


# clean recordings: closed loop (steps then sine, four seeds = four references) and open loop
# (pulse doublets then multi-sine, four seeds = four input sequences); the replay error floor spikes
# in closed loop (stick-slip, saturation) and must not be taken for a discovery
@pytest.mark.parametrize("kind,seed", [("closed", 3), ("closed", 4), ("closed", 5), ("closed", 6),
                                       ("open", 3), ("open", 4), ("open", 5), ("open", 6)])
def test_null_case_verdict_none(kind, seed):
    rep = _run(None, kind=kind, seed=seed)
    assert rep["verdict"]["effect"] == "none", rep["verdict"]["statement"]

"""LuGre passivity: the bound, the one-line warning of parameter validation, the energy account."""
import logging

import numpy as np
import pytest

from hydraulic_ros.model import passivity as pv
from hydraulic_ros.model import plant
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.sim.closed_loop import simulate_open_loop


def test_bound_of_the_thesis_values():
    """Table 5.1: alpha2 alpha0 / alpha1 = 920 * 89 / 184 = 445 N s/m; the thesis' sigma1 range
    (1.64e3 .. 8e5) is outside, sigma1 100 and 300 inside."""
    p = load_parameters()
    assert pv.passivity(p).bound == pytest.approx(445.0, abs=0.1)
    assert not pv.passivity(p).passive
    for s1, passive in ((100.0, True), (300.0, True), (445.0, True), (446.0, False), (1.64e3, False), (8e5, False)):
        assert pv.passivity(p.replace(sigma1=s1)).passive is passive


def test_validation_warns_once_in_one_line(caplog):
    p = load_parameters()
    with caplog.at_level(logging.WARNING, logger="hydraulic_ros.model.passivity"):
        p.replace(sigma1=12345.0)
        p.replace(sigma1=12345.0)  # same friction set: no second warning
        p.replace(sigma1=123.0)  # passive: no warning
    msgs = [r.getMessage() for r in caplog.records if r.name == "hydraulic_ros.model.passivity"]
    assert len(msgs) == 1 and "\n" not in msgs[0]
    assert "sigma1 = 12345 N s/m" in msgs[0] and "445 N s/m" in msgs[0] and "Barabanov and Ortega 2000" in msgs[0]


def test_dissipation_rate_matches_its_closed_form():
    """friction_power = F v - d/dt(sigma0 z^2/2) = sigma0^2 |v| z^2/g + alpha2 v^2 + sigma1 v^2 (1 - sigma0 z sgn(v)/g)."""
    p = load_parameters()
    P = p.to_array()
    rng = np.random.default_rng(3)
    for _ in range(50):
        y = np.zeros(7)
        y[2], y[3], y[6] = 0.05, rng.uniform(-0.05, 0.05), rng.uniform(-7e-3, 7e-3)
        v, z = y[3], y[6]
        g = p["alpha0"] + p["alpha1"] * np.exp(-(v / p["v_s"]) ** 2)
        want = (p["sigma0"] ** 2 * abs(v) * z * z / g + p["alpha2"] * v * v
                + p["sigma1"] * v * v * (1 - p["sigma0"] * z * np.sign(v) / g))
        assert plant.friction_power(0.0, y, P) == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_energy_account_passive_and_not():
    """A passive friction set never releases energy; at sigma1 8e5 the breakaway releases kJ (it
    flings the 0.5 kg piston to the stroke end)."""
    p = load_parameters()
    u = np.full(3000, 10.0)
    low = simulate_open_loop(p.replace(sigma1=300.0), u)
    high = simulate_open_loop(p.replace(sigma1=8e5), u)
    assert low.meta["friction_dissipated_min_j"] >= 0.0 and low["friction_dissipation"][-1] > 0.1
    assert np.all(np.diff(low["friction_dissipation"]) >= -1e-12)  # dissipation only grows
    assert high.meta["friction_dissipated_min_j"] < -1e3

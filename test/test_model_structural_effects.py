"""The rig structures the thesis model leaves out (issue 18), in the plant equations: each term's sign
and size against a hand calculation, the Jacobian against finite differences, the parameters'
refusals, and the neutral defaults bit for bit the reference plant (values computed by the code
before these effects, commit ff50e0b: test/neutral_probes.py)."""
import os
import sys

import numpy as np
import pytest

from hydraulic_ros.exceptions import ParameterError
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.model.plant import (
    P1, P2, PP1, PP2, VL, VP, XL, XP, Z, coulomb_level, effective_bulk_modulus, friction_force, leak_flow,
    load_coupling, plant_jacobian, plant_layout, plant_rhs, rest_state, state_in_layout, valve_flows,
    viscous_coefficient,
)
from hydraulic_ros.model.sensors import SensorArtefacts
from hydraulic_ros.sim.closed_loop import simulate_open_loop

sys.path.insert(0, os.path.dirname(__file__))
from neutral_probes import neutral_values  # noqa: E402

BASE = load_parameters()
# the sizes of the shared recordings s03-s08 (recordings/README.md, structural/)
LINE = dict(line_resistance=1.5e9, line_volume=6e-6)
PRESSURE_FRICTION = dict(friction_pressure_coefficient=5e-5, alpha0=24.0)
LOAD = dict(load_mass=0.35, load_frequency=30.0, load_damping_ratio=0.004)
UNDERLAP = dict(underlap_width=0.35)
THERMAL = dict(beta_drift_rate=-0.08 / 30.0, alpha2_drift_rate=-0.3 / 30.0, leakage_drift_rate=1e-12 / 30.0)
EFFECTS = {"pressure_line": LINE, "pressure_dependent_friction": PRESSURE_FRICTION, "load_compliance": LOAD,
           "valve_underlap": UNDERLAP, "thermal_drift": THERMAL}


def test_neutral_defaults_are_the_reference_plant_bit_for_bit():
    """rhs and Jacobian at 24 states of the default plant and of one with every earlier extension on:
    bit for bit what the code before the structural effects computed. Their noisy 1 s closed loops: within
    1e-7 relative. The runs go through numpy's vectorised sin/exp, whose last bits differ between CPUs
    (AVX-512 math); the loop grows that to 2.1e-9 relative (measured on an AVX-512 EPYC against the
    reference made on another machine); a term that is not neutral moves them by far more (a 1e-14 leak,
    300 times below the catalogue's, or a 1 uV deadband: 5e3 to 8e10 times this tolerance)."""
    old = np.load(os.path.join(os.path.dirname(__file__), "data", "neutral_reference.npz"))
    new = neutral_values()
    assert sorted(old.files) == sorted(new)
    for k in old.files:
        if k.endswith("_run"):
            np.testing.assert_allclose(new[k], old[k], rtol=1e-7, atol=1e-12, err_msg=k)
        else:
            np.testing.assert_array_equal(new[k], old[k], err_msg=k)


def test_layouts():
    """7 states with the structured factorisation unless a hose or a compliant load adds states (11) or the
    pressure-dependent Coulomb level leaves the sparsity (dense 7)."""
    assert plant_layout(BASE) == (7, False)
    assert plant_layout(BASE.replace(**LINE)) == (11, True)
    assert plant_layout(BASE.replace(**LOAD)) == (11, True)
    assert plant_layout(BASE.replace(**PRESSURE_FRICTION)) == (7, True)
    assert plant_layout(BASE.replace(**UNDERLAP)) == (7, False)
    assert plant_layout(BASE.replace(**THERMAL)) == (7, False)
    assert plant_layout(BASE.replace(line_volume=3e-6)) == (7, False)  # the volume alone: no hose


def test_hose_drop_is_r_times_the_chamber_flow():
    """Open loop behind hoses (s03 size): the port pressure leads chamber 1 and trails chamber 2 by R times
    the flow into (out of) the chamber, A v + V/beta dp/dt, in both directions (hand calculation from the
    true states; agreement to 1e-6, measured 2e-8 to 3e-8)."""
    p = BASE.replace(**LINE)
    r_h = p["line_resistance"]
    for u, x0 in ((2.0, 0.03), (-1.5, 0.06)):
        r = simulate_open_loop(p, np.full(1500, u), initial_position=x0)
        k = slice(700, 1400)
        v, x = r["v_p_true"], r["x_p_true"]
        v1 = p["dead_volume_1"] + p.area_1 * x
        v2 = p["dead_volume_2"] + p.area_2 * (p["stroke"] - x)
        q1 = p.area_1 * v + v1 / p["beta"] * np.gradient(r["p1_true"], 1e-3)
        q2 = p.area_2 * v - v2 / p["beta"] * np.gradient(r["p2_true"], 1e-3)
        d1 = (r["p1_port_true"] - r["p1_true"])[k]
        d2 = (r["p2_true"] - r["p2_port_true"])[k]
        assert np.sign(d1.mean()) == np.sign(u) == np.sign(d2.mean())  # flow in: the port leads chamber 1
        assert abs(d1.mean()) > 3e3 and abs(d2.mean()) > 2e3  # kPa: the sensors see it (noise 2 kPa)
        assert np.max(np.abs(d1 - r_h * q1[k])) < 1e-6 * np.mean(np.abs(d1))
        assert np.max(np.abs(d2 - r_h * q2[k])) < 1e-6 * np.mean(np.abs(d2))


def test_hose_at_rest_and_state_layout():
    """At rest the ports sit at the chamber pressures and nothing moves; a 7-state state gets its hose and
    load slots at equilibrium and loses them again."""
    p = BASE.replace(**LINE, **LOAD)
    y = rest_state(p, 0.07)
    assert y[PP1] == y[P1] and y[PP2] == y[P2]
    d = np.zeros(11)
    plant_rhs(0.0, y, 0.0, p.to_array(), d)
    assert np.max(np.abs(d[[P1, P2, PP1, PP2]])) < 1e-6 and np.max(np.abs(d[[VP, VL]])) < 1e-9
    y7 = rest_state(BASE, 0.07)
    np.testing.assert_array_equal(state_in_layout(p, y7)[:7], y7)
    np.testing.assert_array_equal(state_in_layout(BASE, state_in_layout(p, y7)), y7)


def test_underlap_null_flow_and_gain():
    """Underlap w = 0.35 V: at the spool's null each chamber is fed from supply and drained to tank at once,
    q1 = Cv w (sqrt(Ps - p1) - sqrt(p1 - Pt)); the flow gain there is the sum of both edges' and drops to one
    edge's past w (hand calculation with plain square roots: the regularisation dP0 = 1 kPa changes them by
    < 1e-5 at these drops)."""
    p = BASE.replace(**UNDERLAP, valve_null_bias=0.1)
    P = p.to_array()
    w, cv, ps = 0.35, p["Cv"], p["supply_pressure"]
    p1, p2 = 4.0e5, 9.0e5
    q1, q2, g1, g2, _, _ = valve_flows(0.1, p1, p2, P)
    assert q1 == pytest.approx(cv * w * (np.sqrt(ps - p1) - np.sqrt(p1)), rel=1e-5)
    assert q2 == pytest.approx(cv * w * (np.sqrt(p2) - np.sqrt(ps - p2)), rel=1e-5)
    assert q1 > 0 and q2 > 0  # chamber 1 (below Ps/2) fills, chamber 2 (above) drains: both drift to Ps/2
    assert g1 == pytest.approx(cv * (np.sqrt(ps - p1) + np.sqrt(p1)), rel=1e-5)
    assert g2 == pytest.approx(cv * (np.sqrt(p2) + np.sqrt(ps - p2)), rel=1e-5)
    q1o, _, g1o, _, _, _ = valve_flows(0.1 + 0.6, p1, p2, P)  # past the underlap: the P->A edge alone
    assert q1o == pytest.approx(cv * (0.6 + w) * np.sqrt(ps - p1), rel=1e-5)
    assert g1o == pytest.approx(cv * np.sqrt(ps - p1), rel=1e-5)
    # a vanishing underlap is the overlap-free valve
    P0 = p.replace(underlap_width=0.0).to_array()
    Pe = p.replace(underlap_width=1e-12).to_array()
    for xv in (-1.0, -0.05, 0.2, 3.0):
        np.testing.assert_allclose(valve_flows(xv, p1, p2, Pe), valve_flows(xv, p1, p2, P0), rtol=1e-9, atol=1e-18)


def test_pressure_dependent_coulomb_level():
    """Coulomb level alpha0 + c (p1 + p2): in the LuGre steady state the friction is that level plus
    Stribeck and viscous parts (exact), and in steady open-loop sliding of a passive plant (sigma1 300) the
    driving force equals it at the measured pressures (to 1 %: measured 0.08 % and 0.6 %, where the
    pressure term is 58 and 67 N of 96 and 104)."""
    p = BASE.replace(**PRESSURE_FRICTION)
    P = p.to_array()
    assert coulomb_level(5e5, 7e5, P) == (24.0 + 5e-5 * 1.2e6, 5e-5)
    assert coulomb_level(-3e5, 1e5, P) == (24.0, 0.0)  # no negative seal load
    v, p1, p2 = 0.004, 5e5, 7e5
    g = 24.0 + 5e-5 * (p1 + p2) + p["alpha1"] * np.exp(-(v / p["v_s"]) ** 2)
    ff, zd, g_model = friction_force(v, g / p["sigma0"], 0.05, p1, p2, 0.0, P)
    assert g_model == pytest.approx(g, rel=1e-13) and zd == pytest.approx(0.0, abs=1e-15)
    assert ff == pytest.approx(g + p["alpha2"] * v, rel=1e-13)
    passive = p.replace(sigma1=300.0)
    for u, x0 in ((6.0, 0.02), (-6.0, 0.13)):
        r = simulate_open_loop(passive, np.full(2500, u), initial_position=x0)
        k = slice(1500, 2400)
        v, p1, p2 = r["v_p_true"][k], r["p1_true"][k], r["p2_true"][k]
        drive = p1 * p.area_1 - p2 * p.area_2 - p["mass"] * p["gravity"] - p["mass"] * np.gradient(r["v_p_true"], 1e-3)[k]
        hand = np.sign(v) * (24.0 + 5e-5 * (p1 + p2) + p["alpha1"] * np.exp(-(v / p["v_s"]) ** 2)) + p["alpha2"] * v
        assert np.mean(5e-5 * (p1 + p2)) > 50.0
        assert np.mean(drive) == pytest.approx(np.mean(hand), rel=0.01)


def test_load_rings_at_its_coupling_frequency():
    """s05's coupling (0.35 kg, 30 Hz, damping ratio 0.004): at rest the load hangs m_L g/k below the piston
    and nothing moves; displaced by 1 mm it rings at 30 Hz (zero crossings over 15 periods, within 1 %:
    measured 29.995 Hz; the piston, held by its bristles and the oil, moves by 12 um)."""
    p = BASE.replace(**LOAD)
    m_l, k_c, c_c = load_coupling(p.to_array())
    assert k_c == pytest.approx(12435.7, rel=1e-5) and c_c == pytest.approx(0.528, rel=1e-3)  # s05's truth
    y = rest_state(p, 0.07)
    assert y[XP] - y[XL] == pytest.approx(m_l * p["gravity"] / k_c, rel=1e-12)
    d = np.zeros(11)
    plant_rhs(0.0, y, 0.0, p.to_array(), d)
    assert np.max(np.abs(d)) < 1e-9
    y[XL] += 1e-3
    r = simulate_open_loop(p, np.zeros(500), initial_state=y)
    xl = r["x_L_true"] - (y[XL] - 1e-3)
    i = np.flatnonzero(np.sign(xl[1:]) != np.sign(xl[:-1]))
    tc = (i + xl[i] / (xl[i] - xl[i + 1])) * 1e-3
    periods = (len(tc) - 1) / 2
    assert periods >= 14
    assert periods / (tc[-1] - tc[0]) == pytest.approx(30.0, rel=0.01)
    assert np.ptp(r["x_p_true"]) < 0.05 * 1e-3


def test_thermal_drift_rates():
    """beta (1 + r t), alpha2 (1 + r t) and the laminar leak c + r t at run time t (floored at 0)."""
    p = BASE.replace(**THERMAL, leakage_coefficient=2e-13)
    P = p.to_array()
    t = 30.0
    assert effective_bulk_modulus(6e5, P, t)[0] == pytest.approx(p["beta"] * 0.92, rel=1e-14)
    assert viscous_coefficient(0.01, P, t) == pytest.approx(p["alpha2"] * 0.7, rel=1e-14)
    assert leak_flow(6e5, 4e5, P, t)[0] == pytest.approx((2e-13 + 1e-12) * 2e5, rel=1e-12)
    falling = p.replace(leakage_drift_rate=-1e-14).to_array()
    assert leak_flow(6e5, 4e5, falling, 100.0)[0] == 0.0  # 2e-13 - 1e-12: no negative leak
    assert effective_bulk_modulus(6e5, P, 0.0)[0] == p["beta"]


def test_position_sensor_nonlinearity_and_its_inverse():
    """x_meas = x + q (x - centre)^2 (s07: q = -0.6 1/m, 0.54 mm at 30 mm from the centre; the issue's 0.8 mm
    at 40 mm is q = 0.5); the inverse is the physical root to 1e-12 m over the stroke and beyond, scalar and
    array alike, wherever the reading still rises with x (1 + 2 q (x - centre) > 0: here |q| <= 4 1/m)."""
    a = SensorArtefacts(position_quadratic=-0.6, position_centre=0.07)
    assert a.measured_position(0.04) == pytest.approx(0.04 - 0.6 * 0.03 ** 2, abs=1e-15)
    assert SensorArtefacts(position_quadratic=0.5).measured_position(0.11) - 0.11 == pytest.approx(0.8e-3, rel=1e-9)
    x = np.linspace(-0.01, 0.17, 1001)
    for q in (-0.6, 0.6, 4.0, -4.0):
        s = SensorArtefacts(position_quadratic=q, position_centre=0.07)
        m = s.measured_position(x)
        assert np.max(np.abs(s.true_position(m) - x)) < 1e-12
        assert s.true_position(float(m[300])) == s.true_position(m)[300]
    neutral = SensorArtefacts(position_centre=0.02)
    assert neutral.is_neutral() and neutral.measured_position(0.0731) == 0.0731 == neutral.true_position(0.0731)
    assert not a.is_neutral()
    assert SensorArtefacts.from_parameters(a.to_parameters()) == a


def test_refusals():
    """Overlap and underlap at once, or a load heavier than the moving mass: one line naming the parameters."""
    with pytest.raises(ParameterError, match="'deadband_width' and 'underlap_width'"):
        BASE.replace(deadband_width=0.1, underlap_width=0.2)
    with pytest.raises(ParameterError, match="'load_mass'.*below mass"):
        BASE.replace(load_mass=0.5)
    with pytest.raises(ParameterError, match="line_volume"):
        BASE.replace(line_volume=0.0)
    with pytest.raises(ParameterError, match="position_sensor_quadratic"):
        SensorArtefacts.from_parameters({"position_sensor_quadratic": "x"})


@pytest.mark.parametrize("effect", [*EFFECTS, "all"])
def test_jacobian_matches_finite_differences(effect):
    """The analytic Jacobian with each effect on (and all of them with entrained air) against central
    differences of plant_rhs, both spool directions and motions (relative to each row's largest entry;
    the one approximation, the droop's cross-slopes of an underlapped spool, is not exercised here)."""
    changes = EFFECTS.get(effect) or {**LINE, **PRESSURE_FRICTION, **LOAD, "underlap_width": 0.2, **THERMAL,
                                       "air_fraction": 0.01}
    p = BASE.replace(**changes)
    P = p.to_array()
    for xv, v, u, t in ((0.3, 0.004, 1.0, 2.0), (-0.5, -0.006, -2.0, 5.0), (0.1, 1e-4, 0.2, 1.0)):
        y = rest_state(p, 0.06)
        y[0], y[1], y[VP], y[Z] = xv, 30.0, v, 1e-4 * np.sign(v)
        y[P1] += 3e4
        y[P2] -= 2e4
        n = y.size
        if n > 7:
            y[PP1], y[PP2], y[XL], y[VL] = y[P1] + 5e4, y[P2] - 4e4, y[XP] - 1e-4, 0.5 * v
        J = np.zeros((n, n))
        plant_jacobian(t, y, u, P, J)
        fd = np.zeros((n, n))
        for j in range(n):
            h = max(abs(y[j]) * 1e-7, 1e-9)
            yp, ym = y.copy(), y.copy()
            yp[j] += h
            ym[j] -= h
            fp, fm = np.zeros(n), np.zeros(n)
            plant_rhs(t, yp, u, P, fp)
            plant_rhs(t, ym, u, P, fm)
            fd[:, j] = (fp - fm) / (2 * h)
        scale = np.maximum(np.abs(fd), np.abs(J)).max(axis=1, keepdims=True) + 1e-30
        assert np.max(np.abs(J - fd) / scale) < 1e-6, effect

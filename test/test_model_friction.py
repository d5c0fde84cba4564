"""Friction models: steady states agree with eq. 5.12, dynamic models converge to them."""
import numpy as np
import pytest

from hydraulic_ros.model.friction import ClassicalStatic, Dahl, LuGre, StribeckMap


def test_lugre_steady_state_is_stribeck_map():
    lg = LuGre()
    sm = StribeckMap()
    for v in (-0.03, -0.005, 0.001, 0.0058, 0.02):
        f = lg.force(np.full(4000, v), 0.05)  # 200 s at constant velocity (z relaxes at sigma0 |v|/g; exact update)
        assert f[-1] == pytest.approx(sm.steady_state(v), rel=1e-6)
        assert f[-1] == pytest.approx(lg.steady_state(v), rel=1e-6)
    # stiction at v -> 0+ is alpha0 + alpha1 = 273 N (table 5.1)
    assert sm.steady_state(1e-9) == pytest.approx(273.0, rel=1e-6)
    assert lg.stiction == 273.0


def test_lugre_presliding_is_a_spring():
    lg = LuGre()
    dt = 1e-3
    v = np.full(10, 1e-5)  # 0.1 mm/s for 10 ms: 1 um, deep in pre-sliding
    f = lg.force(v, dt)
    z = np.cumsum(v) * dt
    # F ~ sigma0 z + (sigma1 + alpha2) v while z << g/sigma0
    assert f[-1] == pytest.approx(lg.sigma0 * z[-2] + (lg.sigma1 + lg.alpha2) * 1e-5, rel=0.02)


def test_dahl_and_classical():
    d = Dahl(sigma=4e4, coulomb=89.0)
    f = d.force(np.full(6000, 0.01), 1e-3)
    assert f[-1] == pytest.approx(89.0, rel=1e-6)
    assert d.steady_state(-0.01) == -89.0
    c = ClassicalStatic(stiction=273.0, coulomb=89.0, viscous=920.0)
    assert c.steady_state(0.01) == pytest.approx(89.0 + 9.2)
    assert c.steady_state(0.0) == 0.0
    assert c.breakaway(500.0) == 273.0 and c.breakaway(-100.0) == -100.0

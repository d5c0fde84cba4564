"""Calibration: 4-20 mA transducers, LVDT scale, ADC/DAC quantisation."""
import math

import pytest

from hydraulic_ros.drivers import calibration as c

PSI = 6894.757


def test_pressure_transducer_points():
    t = c.LoopTransducer()  # 300 psi, 250 Ohm
    assert t.to_si(4e-3 * 250) == pytest.approx(0.0, abs=1e-9)
    assert t.to_si(20e-3 * 250) == pytest.approx(300 * PSI, rel=1e-12)
    assert t.to_si(12e-3 * 250) == pytest.approx(150 * PSI, rel=1e-12)
    assert 300 * PSI == pytest.approx(2068427.1, abs=0.1)
    assert t.to_volts(t.to_si(3.3)) == pytest.approx(3.3)
    assert t.fault(0.5) and not t.fault(1.0) and t.fault(5.5)


def test_shunt_changes_voltage_not_pressure():
    t = c.LoopTransducer(shunt=500.0)
    assert t.to_si(12e-3 * 500) == pytest.approx(150 * PSI)


def test_lvdt_default_scale():
    cal = c.Calibration()
    assert cal.piston.to_si(-7.0) == pytest.approx(0.0, abs=1e-15)
    assert cal.piston.to_si(7.0) == pytest.approx(0.1524)
    assert cal.piston.to_si(0.0) == pytest.approx(0.0762)
    assert cal.piston.to_volts(0.05) == pytest.approx(0.05 * 14 / 0.1524 - 7)
    assert cal.spool.to_si(2.5) == 2.5


def test_dac_quantisation_and_clamp():
    assert c.DAC_STEP == pytest.approx(20 / 4095)
    assert c.volts_to_dac(-10.0) == 0 and c.volts_to_dac(10.0) == 4095
    assert c.volts_to_dac(25.0) == 4095 and c.volts_to_dac(-1e9) == 0
    assert c.quantise_command(12.0) == pytest.approx(10.0)
    assert c.quantise_command(-12.0) == pytest.approx(-10.0)
    assert c.clamp_command(float("nan")) == 0.0
    # one code apart -> exactly one step
    assert c.dac_to_volts(1001) - c.dac_to_volts(1000) == pytest.approx(20 / 4095)
    # quantisation error at most half a step over the range
    for k in range(-1000, 1001):
        v = k * 0.00999
        assert abs(c.quantise_command(v) - v) <= 0.5 * 20 / 4095 + 1e-12
    assert abs(c.quantise_command(0.0)) == pytest.approx(10 / 4095)  # 0 V is not a code


def test_adc_counts():
    assert c.counts_to_volts(32767) == pytest.approx(10 * 32767 / 32768)
    assert c.volts_to_counts(12.0) == 32767 and c.volts_to_counts(-12.0) == -32768
    assert c.volts_to_counts(1.0) == 3277
    assert c.counts_to_volts(c.volts_to_counts(3.0)) == pytest.approx(3.0, abs=10 / 32768)


def test_from_values_refuses_zero_gain():
    with pytest.raises(ValueError, match="piston_lvdt_gain"):
        c.Calibration.from_values(piston_lvdt_gain=0.0)
    with pytest.raises(ValueError, match="shunt_resistance"):
        c.Calibration.from_values(shunt_resistance=-1.0)
    cal = c.Calibration.from_values(shunt_resistance=100.0)
    assert cal.p1.to_si(12e-3 * 100) == pytest.approx(150 * PSI)
    assert math.isclose(cal.supply.shunt, 100.0)

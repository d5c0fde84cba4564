"""Unit plausibility checks (design: docs/guide/recordings.md: SI units, Pa gauge, m, V)."""
import numpy as np
import pytest

from hydraulic_ros.recording import (Recording, RecordingError, position_unit_problem, pressure_unit_problem,
                                     read_recording, voltage_unit_problem, write_recording_csv)

PSI = 6894.757
N = 200


def _rec(scale_p=1.0, scale_x=1.0, scale_v=1.0):
    t = np.arange(N) * 1e-3
    p1 = np.linspace(5.3e5, 9.0e5, N)
    p2 = np.linspace(6.2e5, 4.0e5, N)
    x_p = np.linspace(0.05, 0.07, N)
    x_v = 2.0 * np.sin(2 * np.pi * 5 * t)
    return Recording(t=t, u=x_v.copy() * scale_v, x_v=x_v * scale_v, x_p=x_p * scale_x,
                     p1=p1 * scale_p, p2=p2 * scale_p)


@pytest.mark.parametrize("scale", [1e-5, 1 / PSI, 1e-6])  # bar, psi, MPa
def test_pressure_not_pa_flagged(scale):
    r = _rec(scale_p=scale)
    msg = pressure_unit_problem("p1", r.p1, r.p2)
    assert msg is not None and msg.startswith("p1 looks like bar or psi, expected Pa")


def test_pressure_in_pa_and_unpressurised_rig_accepted():
    r = _rec()
    assert pressure_unit_problem("p1", r.p1, r.p2) is None
    assert pressure_unit_problem("p1", np.zeros(10), np.zeros(10)) is None  # exact zeros (simulation, valve off)
    noise = np.random.default_rng(0).normal(0, 2e3, 1000)  # unpressurised rig in Pa, sensor noise
    assert pressure_unit_problem("p1", noise, noise[::-1]) is None
    # one chamber near tank while the other is pressurised: Pa
    assert pressure_unit_problem("p2", np.full(10, 300.0), np.full(10, 1.2e6)) is None
    # constant supply in bar is flagged on its own
    assert pressure_unit_problem("p_s", np.full(10, 13.79)).startswith("p_s looks like bar")


def test_position_mm_flagged():
    assert position_unit_problem("x_p", np.linspace(20, 150, 10)).startswith(
        "x_p looks like millimetres, expected metres (max |x_p| = 150")
    assert position_unit_problem("x_p", np.array([3.0, 2.5])) is not None  # > 2 m
    assert position_unit_problem("x_p", np.linspace(0, 0.1524, 10)) is None
    assert position_unit_problem("x_p", np.array([0.16, -0.01])) is None  # overshoot into the stops


def test_voltage_flagged():
    assert voltage_unit_problem("x_v", np.array([0.0, 2500.0])).startswith("x_v reaches 2500 V, way outside +-12 V")
    assert voltage_unit_problem("x_v", np.array([-10.0, 10.0, 11.5])) is None


def test_csv_in_bar_and_mm_rejected(tmp_path):
    p = tmp_path / "bar.csv"
    write_recording_csv(_rec(scale_p=1e-5), p)
    with pytest.raises(RecordingError, match=r"^p1 looks like bar or psi, expected Pa .* in .*bar\.csv$"):
        read_recording(p)
    assert read_recording(p, check_units=False).p1[0] == pytest.approx(5.3)
    p = tmp_path / "mm.csv"
    write_recording_csv(_rec(scale_x=1e3), p)
    with pytest.raises(RecordingError, match=r"^x_p looks like millimetres, expected metres"):
        read_recording(p)
    p = tmp_path / "mv.csv"
    write_recording_csv(_rec(scale_v=1e3), p)
    with pytest.raises(RecordingError, match=r"^x_v reaches 2000 V"):
        read_recording(p)
    p = tmp_path / "ok.csv"
    write_recording_csv(_rec(), p)
    assert read_recording(p).n == N

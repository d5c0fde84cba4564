"""Bode CSV and the thesis' Appendix A tables (design: docs/guide/recordings.md, "Bode data")."""
import numpy as np
import pytest

from hydraulic_ros.recording import RecordingError, read_bode, thesis_table_path


def test_table_A1_valve():
    b = read_bode(thesis_table_path("A1"))
    assert b.n == 33
    assert b.f_hz[0] == 0.05 and b.f_hz[-1] == 410.0
    assert b.amplitude_ratio[0] == 1.0 and b.phase_deg[0] == 0.0
    i = int(np.flatnonzero(b.f_hz == 20)[0])
    assert b.amplitude_ratio[i] == pytest.approx(0.511 / 0.5) and b.phase_deg[i] == -6.47
    i = int(np.flatnonzero(b.f_hz == 274)[0])
    assert b.amplitude_ratio[i] == pytest.approx(0.3735 / 0.5) and b.phase_deg[i] == -90.0
    assert b.phase_deg[-1] == -144.0 and b.amplitude_ratio[-1] == pytest.approx(0.56)
    assert np.all(np.diff(b.f_hz) > 0)
    assert open(thesis_table_path("A.1")).readline().startswith("# Source: Wondimu 2006")


def test_table_A2_piston():
    b = read_bode(thesis_table_path("a2"))
    assert b.n == 7
    np.testing.assert_allclose(b.amplitude_ratio, np.array([4.35, 2.694, 2.39, 1.94, 1.72, 0.87, 0.625]) / 5)
    assert np.all(b.phase_deg == -90.0)
    # integrator-like: K = 0.2 1/s LVDT volts per valve volt (docs/design/plant_model.md) -> |G| ~ K/omega at 0.2 Hz
    assert b.amplitude_ratio[5] * b.omega[5] == pytest.approx(0.219, rel=0.01)


def test_unknown_table():
    with pytest.raises(ValueError, match="unknown thesis table 'B1'"):
        thesis_table_path("B1")


def _write(tmp_path, text):
    p = tmp_path / "bode.csv"
    p.write_text(text)
    return p


def test_round_values_and_extra_columns(tmp_path):
    b = read_bode(_write(tmp_path, "# comment\nf_hz,phase_deg,amplitude_ratio,note\n1,-10,0.9,a\n# mid\n2,-20,0.8,b\n"))
    np.testing.assert_array_equal(b.f_hz, [1, 2])
    np.testing.assert_array_equal(b.phase_deg, [-10, -20])
    assert b.gain_db[0] == pytest.approx(20 * np.log10(0.9))


@pytest.mark.parametrize("text,pattern", [
    ("f,amplitude_ratio,phase_deg\n1,1,0\n", r"column 'f_hz' missing in .*bode\.csv"),
    ("f_hz,amplitude,phase_deg\n1,1,0\n", r"column 'amplitude_ratio' missing .*\(found 'amplitude'; did you mean it\?\)"),
    ("f_hz,amplitude_ratio,phase_deg\n1,1,0\n2,nan,0\n", r"NaN in column 'amplitude_ratio', row 2"),
    ("f_hz,amplitude_ratio,phase_deg\n1,1,0\n2,x,0\n", r"non-numeric value 'x' in column 'amplitude_ratio', row 2"),
    ("f_hz,amplitude_ratio,phase_deg\n0,1,0\n", r"non-positive f_hz 0 in row 1"),
    ("f_hz,amplitude_ratio,phase_deg\n1,1,0\n2,-0.5,0\n", r"non-positive amplitude_ratio -0.5 in row 2"),
    ("f_hz,amplitude_ratio,phase_deg\n1,1,0\n3,1,0\n2,1,0\n", r"frequencies not increasing .* row 3: f_hz = 2 after 3"),
    ("# only a comment\n", r"Bode file .* is empty"),
])
def test_errors(tmp_path, text, pattern):
    with pytest.raises(RecordingError, match=pattern) as e:
        read_bode(_write(tmp_path, text))
    assert "\n" not in str(e.value)


def test_missing_file(tmp_path):
    with pytest.raises(RecordingError, match="Bode file not found"):
        read_bode(tmp_path / "none.csv")

"""Recording CSV: round trip, validation errors (design: docs/guide/recordings.md)."""
import os

import numpy as np
import pytest

from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.recording import Recording, RecordingError, read_recording, write_recording_csv
from hydraulic_ros.sim.integrator import PlantSimulator

DT = 1e-3
N = 300


@pytest.fixture(scope="module")
def sim_rec():
    """An open-loop valve step on the reference plant with docs/design/plant_model.md sensor noise."""
    params = load_parameters()
    sim = PlantSimulator(params, position=0.05)
    rng = np.random.default_rng(1)
    t = np.arange(N) * DT
    u = np.where(t >= 0.05, 2.0, 0.0)
    states = np.array([sim.step(uk, DT).copy() for uk in u])
    return Recording(t=t, u=u,
                     x_v=states[:, 0] + rng.normal(0, 5e-3, N),
                     x_p=states[:, 2] + rng.normal(0, 5e-6, N),
                     p1=states[:, 4] + rng.normal(0, 2e3, N),
                     p2=states[:, 5] + rng.normal(0, 2e3, N),
                     x_ref=np.full(N, 0.06), source="sim")


def _write_lines(path, header, rows):
    with open(path, "w") as fh:
        fh.write(header + "\n")
        for r in rows:
            fh.write(",".join(r) + "\n")


def _csv_from(rec, path, mutate=None):
    write_recording_csv(rec, path)
    if mutate:
        lines = open(path).read().splitlines()
        lines = mutate(lines)
        open(path, "w").write("\n".join(lines) + "\n")
    return str(path)


def test_simulated_step_is_physical(sim_rec):
    # the positive valve step extends the piston and the recording has SI magnitudes
    assert sim_rec.x_p[-1] > sim_rec.x_p[0] + 1e-4
    assert 1e4 < np.median(sim_rec.p1) < 2e6
    assert sim_rec.x_v[-1] == pytest.approx(2.0, abs=0.05)


def test_round_trip_exact(sim_rec, tmp_path):
    path = tmp_path / "rec.csv"
    write_recording_csv(sim_rec, path)
    assert open(path).readline().strip() == "t,u,x_v,x_p,p1,p2,x_ref"
    back = read_recording(path)
    for c in sim_rec.columns:
        np.testing.assert_array_equal(getattr(back, c), getattr(sim_rec, c))
    assert back.p_s is None
    assert back.source == str(path)
    assert back.n == N
    assert back.dt == pytest.approx(DT, rel=1e-9)
    assert back.duration == pytest.approx((N - 1) * DT)
    assert list(back.to_columns()) == ["t", "u", "x_v", "x_p", "p1", "p2", "x_ref"]
    assert not [f for f in os.listdir(tmp_path) if f.endswith(".tmp")]


def test_header_with_p_s_and_without_x_ref(sim_rec, tmp_path):
    rec = Recording(t=sim_rec.t, u=sim_rec.u, x_v=sim_rec.x_v, x_p=sim_rec.x_p, p1=sim_rec.p1,
                    p2=sim_rec.p2, p_s=np.full(N, 1.37895e6))
    path = tmp_path / "r.csv"
    write_recording_csv(rec, path)
    assert open(path).readline().strip() == "t,u,x_v,x_p,p1,p2,p_s"
    back = read_recording(path)
    assert back.x_ref is None and back.p_s[5] == 1.37895e6


def test_slice(sim_rec):
    part = sim_rec.slice(0.1, 0.2)
    assert part.t[0] == pytest.approx(0.1) and part.t[-1] == pytest.approx(0.2)
    assert part.n == 101
    np.testing.assert_array_equal(part.p1, sim_rec.p1[100:201])
    assert part.x_ref is not None and part.p_s is None


def test_extra_columns_ignored_and_any_order(tmp_path):
    rows = [[f"{k * 1e-3}", "0.5", "0.1", "0.05", "5e5", "6e5", "foo"] for k in range(5)]
    path = tmp_path / "r.csv"
    # columns reordered, an unknown text column
    _write_lines(path, "x_p,u,x_v,t,p1,p2,comment", [[r[3], r[1], r[2], r[0], r[4], r[5], r[6]] for r in rows])
    rec = read_recording(path)
    assert rec.t[4] == pytest.approx(0.004) and rec.x_p[0] == 0.05


def test_write_is_atomic_and_keeps_old_file_on_failure(sim_rec, tmp_path, monkeypatch):
    path = tmp_path / "rec.csv"
    path.write_text("old\n")
    import hydraulic_ros.recording.csv_io as csv_io

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(csv_io.os, "replace", boom)
    with pytest.raises(OSError):
        write_recording_csv(sim_rec, path)
    assert path.read_text() == "old\n"
    assert os.listdir(tmp_path) == ["rec.csv"]


# ---------------------------------------------------------------- validation errors

def test_missing_file(tmp_path):
    with pytest.raises(RecordingError, match=r"not found: .*nope\.csv"):
        read_recording(tmp_path / "nope.csv")


def test_empty_file(tmp_path):
    p = tmp_path / "e.csv"
    p.write_text("")
    with pytest.raises(RecordingError, match="e.csv is empty"):
        read_recording(p)


def test_header_only(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text("t,u,x_v,x_p,p1,p2\n")
    with pytest.raises(RecordingError, match="no data rows"):
        read_recording(p)


def test_binary_file(tmp_path):
    p = tmp_path / "b.csv"
    p.write_bytes(b"\xff\xfe\x00\x01garbage")
    with pytest.raises(RecordingError, match="not a text CSV"):
        read_recording(p)


def test_missing_column_suggests_close_match(sim_rec, tmp_path):
    p = _csv_from(sim_rec, tmp_path / "rec.csv", lambda L: [L[0].replace(",x_p,", ",xp,")] + L[1:])
    with pytest.raises(RecordingError) as e:
        read_recording(p)
    msg = str(e.value)
    assert msg == f"column 'x_p' missing in {p} (found 'xp'; did you mean it?)"
    assert "\n" not in msg


def test_missing_column_without_close_match(sim_rec, tmp_path):
    p = _csv_from(sim_rec, tmp_path / "rec.csv",
                  lambda L: [",".join(L[0].split(",")[:5] + ["zzz"] + L[0].split(",")[6:])] + L[1:])
    with pytest.raises(RecordingError, match=r"column 'p2' missing in .*rec\.csv \(header has: t, u"):
        read_recording(p)


def test_non_numeric_cell(sim_rec, tmp_path):
    def mutate(L):
        cells = L[11].split(",")
        cells[4] = "abc"
        L[11] = ",".join(cells)
        return L
    p = _csv_from(sim_rec, tmp_path / "rec.csv", mutate)
    with pytest.raises(RecordingError, match=r"non-numeric value 'abc' in column 'p1', row 11 \(line 12\)"):
        read_recording(p)


def test_short_row(sim_rec, tmp_path):
    p = _csv_from(sim_rec, tmp_path / "rec.csv", lambda L: L[:5] + [",".join(L[5].split(",")[:3])] + L[6:])
    with pytest.raises(RecordingError, match=r"row 5 \(line 6\) .* has 3 cells, column 'x_p' is missing"):
        read_recording(p)


@pytest.mark.parametrize("bad,word", [("nan", "NaN"), ("inf", "infinite value")])
def test_nan_and_inf(sim_rec, tmp_path, bad, word):
    def mutate(L):
        for row in (21, 40):
            cells = L[row].split(",")
            cells[3] = bad
            L[row] = ",".join(cells)
        return L
    p = _csv_from(sim_rec, tmp_path / "rec.csv", mutate)
    with pytest.raises(RecordingError, match=rf"{word} in column 'x_p', row 21 \(line 22\) .*\(2 such rows\)"):
        read_recording(p)


def test_time_not_increasing(sim_rec, tmp_path):
    t = sim_rec.t.copy()
    t[50] = t[49]
    rec = Recording(**{**sim_rec.to_columns(), "t": t})
    p = tmp_path / "rec.csv"
    write_recording_csv(rec, p)
    with pytest.raises(RecordingError, match=r"time not strictly increasing .* row 51 \(line 52\)"):
        read_recording(p)


def test_gap_in_sampling(sim_rec, tmp_path):
    keep = np.ones(N, dtype=bool)
    keep[100:103] = False  # three dropped samples: one 4 ms step
    rec = Recording(**{c: v[keep] for c, v in sim_rec.to_columns().items()})
    p = tmp_path / "rec.csv"
    write_recording_csv(rec, p)
    with pytest.raises(RecordingError, match=r"uneven sampling .* row 101 \(line 102\): step 0\.004 s, median 0\.001 s \(gap"):
        read_recording(p)
    # the same data is accepted when the caller disables the check
    assert read_recording(p, check_sampling=False).n == N - 3


def test_jitter_within_one_percent_accepted(sim_rec, tmp_path):
    t = sim_rec.t + np.random.default_rng(0).uniform(-4e-6, 4e-6, N)  # steps within +-0.8 %
    p = tmp_path / "rec.csv"
    write_recording_csv(Recording(**{**sim_rec.to_columns(), "t": t}), p)
    assert read_recording(p).n == N
    t2 = sim_rec.t.copy()
    t2[200:] += 2e-5  # one step 2 % long
    write_recording_csv(Recording(**{**sim_rec.to_columns(), "t": t2}), p)
    with pytest.raises(RecordingError, match=r"row 201 .* step 0\.00102 s"):
        read_recording(p)


def test_too_few_samples_and_too_short(sim_rec, tmp_path):
    p = tmp_path / "rec.csv"
    write_recording_csv(sim_rec.slice(0.0, 0.0015), p)
    with pytest.raises(RecordingError, match="too few samples .*: 2, need at least 3"):
        read_recording(p)
    write_recording_csv(sim_rec, p)
    with pytest.raises(RecordingError, match=r"too short: 0\.299 s of data, need at least 1 s"):
        read_recording(p, min_duration_s=1.0)
    assert read_recording(p, min_duration_s=0.29).n == N


def test_comment_lines_skipped(sim_rec, tmp_path):
    p = tmp_path / "rec.csv"
    write_recording_csv(sim_rec, p)
    p.write_text("# made on the rig, 2024\n" + p.read_text())
    assert read_recording(p).n == N


def test_lengths_must_match():
    with pytest.raises(RecordingError, match="column 'u' .* has 2 samples, 't' has 3"):
        Recording(t=[0, 1, 2], u=[0, 1], x_v=[0, 0, 0], x_p=[0, 0, 0], p1=[0, 0, 0], p2=[0, 0, 0])


# ----------------------------------------------------------------------------- what real rigs write

def test_gzip_recording_reads_like_plain(tmp_path, sim_rec):
    import gzip

    plain = tmp_path / "rec.csv"
    write_recording_csv(sim_rec, plain)
    gz = tmp_path / "rec.csv.gz"
    gz.write_bytes(gzip.compress(plain.read_bytes()))
    a, b = read_recording(plain), read_recording(gz)
    assert b.n == a.n == N and b.warnings == []
    for c in a.columns:
        assert np.array_equal(getattr(a, c), getattr(b, c)), c


@pytest.mark.parametrize("cut", ["mid_number", "mid_row", "after_comma"])
def test_partial_last_line_dropped_with_warning(tmp_path, sim_rec, cut, caplog):
    plain = tmp_path / "rec.csv"
    write_recording_csv(sim_rec, plain)
    text = plain.read_text()
    last = text.rstrip("\n").rsplit("\n", 1)[1]
    keep = {"mid_number": len(last) - 3, "mid_row": len(last) // 2, "after_comma": last.index(",") + 1}[cut]
    cut_path = tmp_path / "cut.csv"
    cut_path.write_text(text.rstrip("\n")[:len(text.rstrip("\n")) - len(last) + keep])
    with caplog.at_level("WARNING", logger="hydraulic_ros.recording"):
        rec = read_recording(cut_path)
    assert rec.n == N - 1  # every complete row kept, only the partial one dropped
    assert np.array_equal(rec.x_p, read_recording(plain).x_p[:-1])
    assert len(rec.warnings) == 1 and "partial last line" in rec.warnings[0] and "cut.csv" in rec.warnings[0]
    assert any("partial last line" in r.getMessage() for r in caplog.records)


def test_gzip_cut_short_keeps_what_was_written(tmp_path, sim_rec):
    import gzip

    plain = tmp_path / "rec.csv"
    write_recording_csv(sim_rec, plain)
    data = gzip.compress(plain.read_bytes())
    cut = tmp_path / "cut.csv.gz"
    cut.write_bytes(data[: len(data) * 3 // 4])
    rec = read_recording(cut)
    full = read_recording(plain)
    assert N // 2 < rec.n < N
    assert np.array_equal(rec.x_p, full.x_p[: rec.n])
    assert any("gzip stream ends early" in w for w in rec.warnings)


def test_bad_row_inside_file_is_still_refused(tmp_path, sim_rec):
    """Only a partial *last* line is forgiven; a bad row in the middle names file, column and row."""
    plain = tmp_path / "rec.csv"
    write_recording_csv(sim_rec, plain)
    lines = plain.read_text().splitlines()
    cells = lines[10].split(",")
    cells[3] = "abc"
    lines[10] = ",".join(cells)
    plain.write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordingError, match=r"non-numeric value 'abc' in column 'x_p', row 10 \(line 11\)"):
        read_recording(plain)


def test_shared_independent_recordings_read():
    """The recordings the project did not make (../shared/recordings) read as they are (.csv.gz)."""
    from shared_data import shared_recordings

    for path in sorted((shared_recordings() / "independent").glob("*.csv.gz")):
        rec = read_recording(path)
        assert rec.dt == pytest.approx(1e-3, rel=1e-6) and rec.duration >= 20.0 and rec.warnings == []
        assert rec.x_ref is not None


# ----------------------------------------------------------------------------- live-graph sampling

def _jittered(sim_rec, jitter, drop=()):
    t = sim_rec.t + jitter
    keep = np.ones(sim_rec.n, dtype=bool)
    for a, b in drop:
        keep[a:b] = False
    return Recording(**{c: v[keep] for c, v in {**sim_rec.to_columns(), "t": t}.items()})


def test_jitter_and_lost_samples_regularised(sim_rec, tmp_path):
    """Stamps jittering by up to 0.3 of a step and 2 + 4 lost samples: the regularised recording is
    on the 1 ms grid, every sample keeps its values at its grid instant (the jitter is the stamp's),
    the lost samples are counted and interpolated, the held command takes the last value sent."""
    rng = np.random.default_rng(3)
    jit = rng.uniform(-3e-4, 3e-4, N)
    p = tmp_path / "live.csv"
    live = _jittered(sim_rec, jit, [(50, 52), (120, 124)])
    write_recording_csv(live, p)
    with pytest.raises(RecordingError, match="uneven sampling"):
        read_recording(p)  # the strict default still refuses it
    rec = read_recording(p, regularise=True)
    s = rec.sampling
    assert s["lost_samples"] == 6 and s["interpolated_gaps"] == 2 and s["long_gaps"] == []
    assert s["jitter_max_s"] == pytest.approx(np.abs(jit - np.median(jit)).max(), abs=2e-5)
    steps = np.diff(rec.t)
    assert rec.n == N and np.ptp(steps) < 1e-12 and steps[0] == pytest.approx(1e-3, rel=5e-4)  # fitted grid
    assert any("interpolated 6 lost samples in 2 gaps" in w for w in rec.warnings)
    kept = np.ones(N, bool)
    kept[50:52] = kept[120:124] = False
    assert np.array_equal(rec.x_p[kept], sim_rec.x_p[kept]) and np.array_equal(rec.p1[kept], sim_rec.p1[kept])
    # the dropped samples come back close to the truth (x_p moves smoothly), the neighbours' noise aside
    assert np.max(np.abs(rec.x_p[120:124] - sim_rec.x_p[120:124])) < 3e-5
    assert set(np.unique(rec.u)) <= set(np.unique(sim_rec.u))  # held command: only values that were sent


def test_long_gap_splits_and_keeps_the_longest_piece(sim_rec, tmp_path):
    p = tmp_path / "gap.csv"
    write_recording_csv(_jittered(sim_rec, 0.0, [(80, 100)]), p)  # 20 lost samples > 5
    rec = read_recording(p, regularise=True)
    s = rec.sampling
    assert len(s["pieces"]) == 2 and s["long_gaps"][0][2] == 20
    assert rec.t[0] == pytest.approx(sim_rec.t[100]) and rec.n == N - 100
    assert any("split the recording into 2 pieces" in w for w in rec.warnings)


def test_jitter_beyond_half_a_step_refused(sim_rec, tmp_path):
    t = sim_rec.t.copy()
    t[40] = t[39] + 0.2e-3  # 0.8 ms early: would land on the previous sample's slot
    p = tmp_path / "bad.csv"
    write_recording_csv(Recording(**{**sim_rec.to_columns(), "t": t}), p)
    with pytest.raises(RecordingError, match=r"jitter .* row 41 .* exceeds half the sample step"):
        read_recording(p, regularise=True)

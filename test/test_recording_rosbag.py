"""rosbag2 recordings of the graph's topics (design: docs/guide/recordings.md; topics.py)."""
import os

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from hydraulic_ros import topics
from hydraulic_ros.model.parameters import load_parameters
from hydraulic_ros.recording import Recording, RecordingError, read_recording, write_recording_csv
from hydraulic_ros.recording.rosbag_io import (FLOAT64, FLOAT64_MULTIARRAY, FLUID_PRESSURE, JOINT_STATE, TYPESTORE,
                                               read_rosbag, write_raw_bag, write_rosbag)
from hydraulic_ros.sim.integrator import PlantSimulator

DT = 1e-3
N = 200


def T(rel, ns="/hydraulic"):
    """The absolute name of a graph topic, as a bag stores it."""
    return topics.absolute(rel, ns)


@pytest.fixture(scope="module")
def sim_rec():
    params = load_parameters()
    sim = PlantSimulator(params, position=0.05)
    t = 0.5 + np.arange(N) * DT
    u = np.where(np.arange(N) >= 20, -1.5, 0.0)
    s = np.array([sim.step(uk, DT).copy() for uk in u])
    return Recording(t=t, u=u, x_v=s[:, 0], x_p=s[:, 2], p1=s[:, 4], p2=s[:, 5],
                     x_ref=np.where(np.arange(N) >= 50, 0.04, 0.05), p_s=np.full(N, 1.37895e6))


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_round_trip_csv_bag_csv(sim_rec, tmp_path, storage):
    """Both rosbag2 storages (MCAP: ros2 bag record's default since Jazzy; sqlite3), written with rosbags."""
    csv1 = tmp_path / "a.csv"
    write_recording_csv(sim_rec, csv1)
    rec1 = read_recording(csv1)
    write_rosbag(rec1, tmp_path / "bag", storage=storage)
    meta = (tmp_path / "bag" / "metadata.yaml").read_text()
    assert f"storage_identifier: {storage}" in meta
    assert any(f.endswith(".mcap" if storage == "mcap" else ".db3") for f in os.listdir(tmp_path / "bag"))
    rec2 = read_recording(tmp_path / "bag")  # a folder is read as a bag
    assert rec2.columns == rec1.columns
    np.testing.assert_allclose(rec2.t, rec1.t, rtol=0, atol=1e-9)  # stamps are integer ns
    for c in ("u", "x_v", "x_p", "p1", "p2", "x_ref", "p_s"):
        np.testing.assert_array_equal(getattr(rec2, c), getattr(rec1, c), err_msg=c)
    assert rec1.x_p[-1] < rec1.x_p[0]  # negative command retracts
    csv2 = tmp_path / "b.csv"
    write_recording_csv(rec2, csv2)
    rec3 = read_recording(csv2)
    for c in rec1.columns:
        np.testing.assert_allclose(getattr(rec3, c), getattr(rec1, c), rtol=0, atol=1e-9)
    # also via the metadata.yaml path
    assert read_recording(tmp_path / "bag" / "metadata.yaml").n == N


def test_bag_contents(sim_rec, tmp_path):
    write_rosbag(sim_rec, tmp_path / "bag")
    with Reader(tmp_path / "bag") as r:
        conns = {c.topic: c.msgtype for c in r.connections}
        assert conns == {T(topics.JOINT_STATES): JOINT_STATE, T(topics.CHAMBER_1_PRESSURE): FLUID_PRESSURE,
                         T(topics.CHAMBER_2_PRESSURE): FLUID_PRESSURE, T(topics.SUPPLY_PRESSURE): FLUID_PRESSURE,
                         T(topics.VALVE_COMMAND): FLOAT64, T(topics.SETPOINT): FLOAT64}
        assert r.message_count == 6 * N
        seen = {}
        for conn, stamp, data in r.messages():
            if conn.topic in seen:
                continue
            msg = TYPESTORE.deserialize_cdr(data, conn.msgtype)
            seen[conn.topic] = (stamp, msg)
    stamp0 = int(round(0.5 * 1e9))
    js_stamp, js = seen[T(topics.JOINT_STATES)]
    assert js_stamp == stamp0 and js.header.stamp.sec == 0 and js.header.stamp.nanosec == 500_000_000
    assert list(js.name) == ["piston", "spool"]
    assert list(js.position) == [sim_rec.x_p[0], sim_rec.x_v[0]]
    assert list(js.velocity) == [0.0, 0.0] and list(js.effort) == [0.0, 0.0]
    st, p1 = seen[T(topics.CHAMBER_1_PRESSURE)]
    assert st == stamp0 and p1.header.stamp.nanosec == 500_000_000
    assert p1.fluid_pressure == sim_rec.p1[0] and p1.variance == 0.0
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".")]  # temporary folder removed


def test_existing_bag_not_overwritten(sim_rec, tmp_path):
    (tmp_path / "bag").mkdir()
    with pytest.raises(RecordingError, match="exists already, not overwriting"):
        write_rosbag(sim_rec, tmp_path / "bag")
    assert os.listdir(tmp_path / "bag") == []


def _hdr(ns):
    Header, Time = TYPESTORE.types["std_msgs/msg/Header"], TYPESTORE.types["builtin_interfaces/msg/Time"]
    return Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="")


def _js(ns, x_p, x_v, names=("spool", "piston")):
    JS = TYPESTORE.types[JOINT_STATE]
    pos = {"piston": x_p, "spool": x_v, names[0]: x_v, names[1]: x_p} if "piston" not in names else \
        {"piston": x_p, "spool": x_v}
    return (T(topics.JOINT_STATES), JOINT_STATE,
            TYPESTORE.serialize_cdr(JS(header=_hdr(ns), name=list(names),
                                       position=np.array([pos[n] for n in names]),
                                       velocity=np.zeros(2), effort=np.zeros(2)), JOINT_STATE))


def _fp(topic, ns, p):
    FP = TYPESTORE.types[FLUID_PRESSURE]
    return topic, FLUID_PRESSURE, TYPESTORE.serialize_cdr(FP(header=_hdr(ns), fluid_pressure=p, variance=0.0),
                                                          FLUID_PRESSURE)


def _f64(topic, v):
    return topic, FLOAT64, TYPESTORE.serialize_cdr(TYPESTORE.types[FLOAT64](data=v), FLOAT64)


def _bag(path, items, ns="/hydraulic"):
    """items: (receive_ns, (topic, msgtype, data)), topics in the default namespace; ``ns``: moved there."""
    def moved(tp):
        return tp if ns == "/hydraulic" else ns + tp[len("/hydraulic"):]

    write_raw_bag(path, [(moved(tp), mt, rx, d) for rx, (tp, mt, d) in sorted(items, key=lambda x: x[0])])
    return path


MS = 1_000_000


def _sensor_items(n, skip=(), delay=300_000):
    """Samples every 1 ms from 10 ms; pressures arrive late (receive = stamp + delay)."""
    items = []
    for k in range(n):
        ns = 10 * MS + k * MS
        items.append((ns + 100_000, _js(ns, 0.05 + 1e-4 * k, 0.01 * k)))
        if k not in skip:
            items.append((ns + delay, _fp(T(topics.CHAMBER_1_PRESSURE), ns, 5e5 + k)))
        items.append((ns + delay + 1, _fp(T(topics.CHAMBER_2_PRESSURE), ns, 6e5 - k)))
    return items


def test_zero_order_hold_and_stamp_matching(tmp_path):
    items = _sensor_items(20)
    # commands at 200 Hz, the first after sample 3 was received; setpoint once
    items += [(10 * MS + 3 * MS + 200_000 + j * 5 * MS, _f64(T(topics.VALVE_COMMAND), 1.0 + j)) for j in range(4)]
    items.append((10 * MS + 7 * MS + 100_000, _f64(T(topics.SETPOINT), 0.06)))  # at the receive time of sample 7
    rec = read_rosbag(_bag(tmp_path / "bag", items))
    assert rec.n == 20
    np.testing.assert_allclose(rec.t, 0.010 + np.arange(20) * 1e-3, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rec.p1, 5e5 + np.arange(20))
    np.testing.assert_array_equal(rec.p2, 6e5 - np.arange(20))
    np.testing.assert_allclose(rec.x_p, 0.05 + 1e-4 * np.arange(20))  # names in [spool, piston] order
    np.testing.assert_allclose(rec.x_v, 0.01 * np.arange(20))
    # command j received between samples 3+5j and 4+5j: held from sample 4+5j; 0 V before the first
    expected_u = np.array([0.0] * 4 + [1.0] * 5 + [2.0] * 5 + [3.0] * 5 + [4.0])
    np.testing.assert_array_equal(rec.u, expected_u)
    # setpoint received exactly with sample 7 ("at or before"); earlier samples take its value
    np.testing.assert_array_equal(rec.x_ref, np.full(20, 0.06))
    assert rec.p_s is None


def test_missing_required_topic(tmp_path):
    items = _sensor_items(10)  # no valve command
    with pytest.raises(RecordingError, match=r"bag .* lacks required topic /hydraulic/valve_command \(has: "):
        read_rosbag(_bag(tmp_path / "bag", items))
    items = [it for it in _sensor_items(10) if it[1][0] != T(topics.CHAMBER_2_PRESSURE)]
    with pytest.raises(RecordingError, match=r"lacks required topics /hydraulic/chamber_2/pressure, "
                                             r"/hydraulic/valve_command"):
        read_rosbag(_bag(tmp_path / "bag2", items))


def test_pressure_missing_mid_recording(tmp_path):
    items = _sensor_items(20, skip=(0, 12, 13)) + [(0, _f64(T(topics.VALVE_COMMAND), 0.5))]
    with pytest.raises(RecordingError, match=r"no chamber_1/pressure message with the stamp of "
                                             r"sample 13 \(t = 0\.022000000 s; 2 such samples\)"):
        read_rosbag(_bag(tmp_path / "bag", items), strict=True)
    # by default (a live graph loses a best-effort message now and then) they are dropped and filled
    rec = read_rosbag(tmp_path / "bag")
    assert rec.n == 19 and rec.t[0] == pytest.approx(0.011)  # a sample at the start without pressure: dropped
    assert any("2 samples without both chamber pressures" in w for w in rec.warnings)
    assert any("2 missing samples" in w for w in rec.warnings)
    np.testing.assert_allclose(rec.p1, 5e5 + np.arange(1, 20), rtol=0, atol=1e-6)  # 12, 13 interpolated
    assert np.all(rec.u == 0.5)


def test_bad_joint_names(tmp_path):
    items = [(MS, _js(MS, 0.05, 0.0, names=("a", "b")))] + _sensor_items(3)[1:] + [(0, _f64(T(topics.VALVE_COMMAND), 0.0))]
    with pytest.raises(RecordingError, match=r"joint_states message 1 .* names \['a', 'b'\], expected 'piston'"):
        read_rosbag(_bag(tmp_path / "bag", items))


def test_not_a_bag(tmp_path):
    (tmp_path / "d").mkdir()
    with pytest.raises(RecordingError, match="not a rosbag2 folder"):
        read_recording(tmp_path / "d")
    with pytest.raises(RecordingError, match="bag folder not found"):
        read_rosbag(tmp_path / "none")


def test_short_gaps_filled_long_gaps_refused(tmp_path):
    """A live graph loses a sample now and then (a late period, a dropped best-effort message): up to 10
    missing samples on the grid are interpolated, with a warning; longer gaps are reported like a CSV gap."""
    def without(lo, hi):
        return [it for it in _sensor_items(40) if not (it[1][0] != T(topics.VALVE_COMMAND) and
                                                       lo * MS < it[0] - 10 * MS < hi * MS)] + [(0, _f64(T(topics.VALVE_COMMAND), 0.5))]

    rec = read_rosbag(_bag(tmp_path / "short", without(12, 14)))  # samples 13 and 14 lost
    assert rec.n == 40 and any("1 short gap (2 missing samples" in w for w in rec.warnings)
    np.testing.assert_allclose(rec.t, 0.010 + np.arange(40) * 1e-3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec.x_p, 0.05 + 1e-4 * np.arange(40), rtol=0, atol=1e-12)  # linear data: exact
    np.testing.assert_allclose(rec.p1, 5e5 + np.arange(40), rtol=0, atol=1e-6)
    assert np.all(rec.u == 0.5)
    with pytest.raises(RecordingError, match=r"uneven sampling in .*long at sample 12 \(t = 0\.033 s\): step 0\.013 s"):
        read_rosbag(_bag(tmp_path / "long", without(11, 23)))  # 12 lost: too many to make up


def _diag(stamp_ns, u):
    """controller_diagnostics for the sample of ``stamp_ns``: the command sent for it is ``u``."""
    D = TYPESTORE.types[FLOAT64_MULTIARRAY]
    Layout, Dim = TYPESTORE.types["std_msgs/msg/MultiArrayLayout"], TYPESTORE.types["std_msgs/msg/MultiArrayDimension"]
    data = np.zeros(len(topics.DIAGNOSTICS_FIELDS))
    data[topics.DIAGNOSTICS_FIELDS.index("u_V")] = u
    msg = D(layout=Layout(dim=[Dim(label=topics.stamp_label(stamp_ns // 10**9, stamp_ns % 10**9), size=len(data),
                                   stride=len(data))], data_offset=0), data=data)
    return T(topics.CONTROLLER_DIAGNOSTICS), FLOAT64_MULTIARRAY, TYPESTORE.serialize_cdr(msg, FLOAT64_MULTIARRAY)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_command_paired_with_its_sample_by_the_diagnostics_stamp(tmp_path, storage):
    """A live graph: the command answering sample k arrives after it (receive time), so a receive-time
    hold would give row k the answer to sample k-1; the controller's diagnostics name the sample."""
    n = 20
    items = _sensor_items(n)
    for k in range(n):
        ns = 10 * MS + k * MS
        items.append((ns + 400_000, _f64(T(topics.VALVE_COMMAND), 0.1 * k)))  # answer to sample k, 0.4 ms later
        items.append((ns + 400_001, _diag(ns, 0.1 * k)))
    path = tmp_path / "bag"
    write_raw_bag(path, [(tp, mt, rx, d) for rx, (tp, mt, d) in sorted(items, key=lambda x: x[0])], storage=storage)
    rec = read_rosbag(path)
    np.testing.assert_allclose(rec.u, 0.1 * np.arange(n), rtol=0, atol=1e-15)
    # without the diagnostics the hold lags one sample (what a bag of the command topic alone can say)
    items = [it for it in items if it[1][0] != T(topics.CONTROLLER_DIAGNOSTICS)]
    rec = read_rosbag(_bag(tmp_path / "bag2", items))
    np.testing.assert_allclose(rec.u, np.r_[0.0, 0.1 * np.arange(n - 1)], rtol=0, atol=1e-15)


def test_namespace_found_and_several_graphs_refused(tmp_path):
    items = _sensor_items(10) + [(0, _f64(T(topics.VALVE_COMMAND), 0.5))]
    rec = read_rosbag(_bag(tmp_path / "cyl2", items, ns="/cyl2"))  # `__ns:=/cyl2` graph: found by itself
    assert rec.n == 10 and np.all(rec.u == 0.5)
    both = [(tp, mt, rx, d) for rx, (tp, mt, d) in sorted(items, key=lambda x: x[0])]
    both += [("/cyl2" + tp[len("/hydraulic"):], mt, rx, d) for tp, mt, rx, d in both]
    write_raw_bag(tmp_path / "both", sorted(both, key=lambda m: m[2]))
    with pytest.raises(RecordingError, match=r"several namespaces \(/cyl2, /hydraulic\)"):
        read_rosbag(tmp_path / "both")
    assert read_rosbag(tmp_path / "both", namespace="cyl2").n == 10


def test_bag_storage_choice_refused_with_one_line(sim_rec, tmp_path):
    with pytest.raises(RecordingError, match="storage 'zip' unknown; allowed: mcap, sqlite3"):
        write_rosbag(sim_rec, tmp_path / "bag", storage="zip")

"""rosbag2 recordings of the node graph's own topics (design: docs/guide/recordings.md).

Uses the pure-Python ``rosbags`` library, no ROS install needed. Both storage
formats of rosbag2 are read, MCAP (what ``ros2 bag record`` writes by default
since Jazzy, and in Kilted) and sqlite3 (``-s sqlite3``); the bags written here
are MCAP unless ``storage="sqlite3"``.

Topics are those of one graph, ``NS/joint_states`` ... (hydraulic_ros.topics;
``NS`` = ``/hydraulic`` by default). The reader finds the namespace itself when
the bag holds one graph; with several, pass ``namespace``. Mapping:

- ``joint_states`` (JointState ``[piston, spool]``): one sample per message;
  ``t`` = header stamp, ``x_p``, ``x_v`` from ``position``.
- ``chamber_1/pressure``, ``chamber_2/pressure`` (FluidPressure): ``p1``, ``p2``
  matched to the sample by header stamp.
- ``u``: if ``controller_diagnostics`` is in the bag, the command the
  controller sent for each sample (``u_V`` of the diagnostics labelled with the
  sample's stamp; the command answering sample k is the one the plant holds
  from t_k on); for samples without one, and in bags without diagnostics,
  ``valve_command`` (Float64) as a zero-order hold of the latest message
  received at or before the sample was received (0 V before the first).
- ``setpoint`` (Float64, optional): ``x_ref``, same hold; samples before the
  first setpoint take the first setpoint value.
- ``supply/pressure`` (FluidPressure, optional): ``p_s``, by stamp where stamps
  match, else held like the setpoint.

"Received" is the bag timestamp. :func:`write_rosbag` writes header stamps and
bag timestamps both equal to ``t`` (ns), so CSV -> bag -> CSV round trips.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from typing import Iterable

import numpy as np

from .. import topics
from .csv_io import Recording, RecordingError, validate_recording
from . import units

try:  # rosbags >= 0.10
    from rosbags.typesys import Stores, get_typestore

    TYPESTORE = get_typestore(Stores.ROS2_KILTED)
except ImportError:  # pragma: no cover - older rosbags
    TYPESTORE = None

JOINT_STATE = "sensor_msgs/msg/JointState"
FLUID_PRESSURE = "sensor_msgs/msg/FluidPressure"
FLOAT64 = "std_msgs/msg/Float64"
FLOAT64_MULTIARRAY = "std_msgs/msg/Float64MultiArray"

TOPIC_TYPES = {  # relative names (topics.py)
    topics.JOINT_STATES: JOINT_STATE,
    topics.CHAMBER_1_PRESSURE: FLUID_PRESSURE,
    topics.CHAMBER_2_PRESSURE: FLUID_PRESSURE,
    topics.VALVE_COMMAND: FLOAT64,
    topics.SETPOINT: FLOAT64,
    topics.SUPPLY_PRESSURE: FLUID_PRESSURE,
    topics.CONTROLLER_DIAGNOSTICS: FLOAT64_MULTIARRAY,
}
REQUIRED_TOPICS = (topics.JOINT_STATES, topics.CHAMBER_1_PRESSURE, topics.CHAMBER_2_PRESSURE,
                   topics.VALVE_COMMAND)
BAG_VERSION = 9
STORAGES = ("mcap", "sqlite3")
_DIAG_U = topics.DIAGNOSTICS_FIELDS.index("u_V")


def _storage_plugin(storage: str):
    from rosbags.rosbag2 import StoragePlugin

    if storage not in STORAGES:
        raise RecordingError(f"bag storage '{storage}' unknown; allowed: {', '.join(STORAGES)}")
    return StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3


def split_topic(topic: str) -> tuple[str, str] | None:
    """``(namespace, relative name)`` of a graph topic (``/cyl2/joint_states`` -> ``("/cyl2", "joint_states")``),
    None for other topics.

    Parameters
    ----------
    topic : str
        Absolute topic name.

    Returns
    -------
    tuple of str or None
        (namespace, relative name).
    """
    for rel in TOPIC_TYPES:
        if topic.endswith("/" + rel):
            return topic[:-len(rel) - 1] or "/", rel
    return None


def bag_namespace(topic_names, source: str, namespace: str | None = None) -> str:
    """The graph namespace of a bag's topics: ``namespace`` if given, else the one namespace that has a
    ``joint_states`` topic (RecordingError for none or several).

    Parameters
    ----------
    topic_names : iterable of str
        The bag's topics.
    source : str
        Bag name for the message.
    namespace : str, optional
        The namespace asked for.

    Returns
    -------
    str
        The namespace (``/`` for the root).

    Raises
    ------
    RecordingError
        If no or several namespaces have a ``joint_states`` topic.
    """
    if namespace is not None:
        return "/" + namespace.strip("/") if namespace.strip("/") else "/"
    found = sorted({ns for ns, rel in filter(None, map(split_topic, topic_names)) if rel == topics.JOINT_STATES})
    if len(found) > 1:
        raise RecordingError(f"bag {source} holds the graphs of several namespaces ({', '.join(found)}); "
                             "choose one (namespace=...)")
    return found[0] if found else topics.DEFAULT_NAMESPACE


def _ns(t: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def _stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def deserialize(data, msgtype: str):
    """CDR bytes -> rosbags message, tolerant of the size quirks of rclpy/Fast CDR output.

    rclpy serialises a JointState with empty ``velocity``/``effort`` with 8 bytes
    of trailing alignment that rosbags' strict size check rejects; retry with
    the trailing padding trimmed (or missing padding added).

    Parameters
    ----------
    data : bytes-like
        Serialised message.
    msgtype : str
        Message type, e.g. ``"sensor_msgs/msg/JointState"``.

    Returns
    -------
    object
        The rosbags message.
    """
    data = bytes(data)
    try:
        return TYPESTORE.deserialize_cdr(data, msgtype)
    except Exception as first:  # rosbags SerdeError: size mismatch
        for k in range(1, 9):
            for cand in (data[:-k], data + b"\0" * k):
                try:
                    return TYPESTORE.deserialize_cdr(cand, msgtype)
                except Exception:
                    continue
        raise first


# ----------------------------------------------------------------------------- writing

def _new_bag_dir(bag_dir: str):
    """Create a temporary sibling folder; the bag goes to tmp/<name>, renamed into place at the end."""
    bag_dir = os.path.abspath(os.fspath(bag_dir))
    parent = os.path.dirname(bag_dir)
    if not os.path.isdir(parent):
        raise RecordingError(f"cannot write {bag_dir}: folder {parent} does not exist")
    if os.path.exists(bag_dir):
        raise RecordingError(f"{bag_dir} exists already, not overwriting")
    tmp = tempfile.mkdtemp(dir=parent, prefix="." + os.path.basename(bag_dir) + ".", suffix=".tmp")
    return bag_dir, tmp, os.path.join(tmp, os.path.basename(bag_dir))


def _finish_bag_dir(bag_dir: str, tmp: str, inner: str, ok: bool) -> None:
    try:
        if ok:
            os.rename(inner, bag_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def write_raw_bag(bag_dir, messages: Iterable[tuple[str, str, int, bytes]], storage: str = "mcap") -> int:
    """Write already serialised CDR messages ``(topic, msgtype, timestamp_ns, data)`` (absolute topic
    names) to a new bag (``storage``: ``mcap``, as ``ros2 bag record`` writes by default, or ``sqlite3``).

    Used by the live recorder to keep exactly what was received. Returns the message count.

    Parameters
    ----------
    bag_dir : str or os.PathLike
        New bag folder.
    messages : iterable of tuple
        ``(topic, msgtype, timestamp_ns [ns], data)``.
    storage : str, optional
        ``"mcap"`` or ``"sqlite3"``.

    Returns
    -------
    int
        Number of messages written.
    """
    from rosbags.rosbag2 import Writer

    plugin = _storage_plugin(storage)
    bag_dir, tmp, inner = _new_bag_dir(bag_dir)
    ok = False
    count = 0
    try:
        with Writer(inner, version=BAG_VERSION, storage_plugin=plugin) as writer:
            conns = {}
            for topic, msgtype, stamp, data in messages:
                if topic not in conns:
                    conns[topic] = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
                writer.write(conns[topic], int(stamp), bytes(data))
                count += 1
        ok = True
    finally:
        _finish_bag_dir(bag_dir, tmp, inner, ok)
    return count


def recording_messages(rec: Recording, namespace: str = topics.DEFAULT_NAMESPACE):
    """Yield ``(topic, msgtype, timestamp_ns, cdr bytes)`` for ``rec`` in time order (see module doc),
    topics in ``namespace``.

    Parameters
    ----------
    rec : Recording
        The recording (SI units: positions [m], pressures [Pa], command [V]).
    namespace : str, optional
        Graph namespace of the topics.

    Returns
    -------
    iterator of tuple
        ``(topic, msgtype, timestamp_ns [ns], data)``.
    """
    T = {rel: topics.absolute(rel, namespace) for rel in TOPIC_TYPES}
    ts = TYPESTORE
    JointState = ts.types[JOINT_STATE]
    FluidPressure = ts.types[FLUID_PRESSURE]
    Float64 = ts.types[FLOAT64]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    stamps = _ns(rec.t)
    if rec.n and stamps[0] < 0:
        raise RecordingError(f"cannot write {rec.source or 'recording'} as a bag: t starts at {rec.t[0]:g} s < 0")
    zeros2 = np.zeros(2)
    names = [topics.PISTON_JOINT, topics.SPOOL_JOINT]
    for i in range(rec.n):
        ns = int(stamps[i])
        header = Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id="")
        # rosbags rejects a message ending in an empty float64 array: fill velocity/effort with zeros
        js = JointState(header=header, name=names,
                        position=np.array([rec.x_p[i], rec.x_v[i]], dtype=np.float64),
                        velocity=zeros2.copy(), effort=zeros2.copy())
        yield T[topics.JOINT_STATES], JOINT_STATE, ns, ts.serialize_cdr(js, JOINT_STATE)
        for topic, p in ((topics.CHAMBER_1_PRESSURE, rec.p1), (topics.CHAMBER_2_PRESSURE, rec.p2)) + (
                ((topics.SUPPLY_PRESSURE, rec.p_s),) if rec.p_s is not None else ()):
            msg = FluidPressure(header=header, fluid_pressure=float(p[i]), variance=0.0)
            yield T[topic], FLUID_PRESSURE, ns, ts.serialize_cdr(msg, FLUID_PRESSURE)
        yield T[topics.VALVE_COMMAND], FLOAT64, ns, ts.serialize_cdr(Float64(data=float(rec.u[i])), FLOAT64)
        if rec.x_ref is not None:
            yield T[topics.SETPOINT], FLOAT64, ns, ts.serialize_cdr(Float64(data=float(rec.x_ref[i])), FLOAT64)


def write_rosbag(rec: Recording, bag_dir, storage: str = "mcap", namespace: str = topics.DEFAULT_NAMESPACE) -> None:
    """Write ``rec`` as a rosbag2 (``storage`` mcap or sqlite3) of the graph's topics in ``namespace``;
    header stamp = bag time = ``t``.

    The bag is written to a temporary folder and renamed into place; an
    existing ``bag_dir`` is an error (rosbag2 folders are never overwritten here).

    Parameters
    ----------
    rec : Recording
        The recording (SI units).
    bag_dir : str or os.PathLike
        New bag folder (must not exist).
    storage : str, optional
        ``"mcap"`` or ``"sqlite3"``.
    namespace : str, optional
        Graph namespace of the topics.
    """
    write_raw_bag(bag_dir, recording_messages(rec, namespace), storage=storage)


# ----------------------------------------------------------------------------- reading

def _hold(recv_ns: np.ndarray, values: np.ndarray, at_ns: np.ndarray, before: float | None) -> np.ndarray:
    """Zero-order hold: latest value with recv <= at; ``before`` (or the first value) before the first."""
    order = np.argsort(recv_ns, kind="stable")
    r, v = recv_ns[order], values[order]
    idx = np.searchsorted(r, at_ns, side="right") - 1
    out = v[np.clip(idx, 0, None)].astype(float)
    out[idx < 0] = v[0] if before is None else before
    return out


def recording_from_messages(messages: Iterable[tuple[str, int, object]], source: str,
                            strict: bool = True) -> Recording:
    """Assemble a :class:`Recording` from deserialised ``(topic, receive_ns, msg)`` messages (relative
    topic names, :data:`TOPIC_TYPES`).

    ``strict``: a sample in the middle without a matching chamber pressure is an
    error; otherwise such samples are dropped (with a warning; :func:`fill_short_gaps` then makes up
    short runs of them). Samples at the start or end that
    lack a pressure are always dropped (the recorder started/stopped between messages).

    Parameters
    ----------
    messages : iterable of tuple
        ``(relative topic, receive time [ns], message)``.
    source : str
        Name of the bag, for messages and ``Recording.source``.
    strict : bool, optional
        Refuse an incomplete sample in the middle.

    Returns
    -------
    Recording
        The recording (SI units), not yet validated.

    Raises
    ------
    RecordingError
        One line, e.g. for an incomplete sample when ``strict``.
    """
    js_stamp, js_recv, x_p, x_v = [], [], [], []
    press = {topics.CHAMBER_1_PRESSURE: {}, topics.CHAMBER_2_PRESSURE: {}}
    supply_stamp, supply_recv, supply_val = [], [], []
    cmd_recv, cmd_val, sp_recv, sp_val = [], [], [], []
    diag_u: dict[int, float] = {}  # sample stamp (ns) -> command sent for it
    counts = {t: 0 for t in TOPIC_TYPES}
    i_piston = i_spool = None
    for topic, recv, msg in messages:
        if topic not in counts:
            continue
        counts[topic] += 1
        if topic == topics.JOINT_STATES:
            names = list(msg.name)
            if i_piston is None or names[i_piston:i_piston + 1] != [topics.PISTON_JOINT] \
                    or names[i_spool:i_spool + 1] != [topics.SPOOL_JOINT]:
                try:
                    i_piston, i_spool = names.index(topics.PISTON_JOINT), names.index(topics.SPOOL_JOINT)
                except ValueError:
                    raise RecordingError(
                        f"{topics.JOINT_STATES} message {counts[topic]} in {source} has names {names}, "
                        f"expected '{topics.PISTON_JOINT}' and '{topics.SPOOL_JOINT}'") from None
            pos = msg.position
            if len(pos) <= max(i_piston, i_spool):
                raise RecordingError(f"{topics.JOINT_STATES} message {counts[topic]} in {source} has "
                                     f"{len(pos)} positions for names {names}")
            js_stamp.append(_stamp_ns(msg.header))
            js_recv.append(int(recv))
            x_p.append(float(pos[i_piston]))
            x_v.append(float(pos[i_spool]))
        elif topic in press:
            press[topic][_stamp_ns(msg.header)] = float(msg.fluid_pressure)
        elif topic == topics.SUPPLY_PRESSURE:
            supply_stamp.append(_stamp_ns(msg.header))
            supply_recv.append(int(recv))
            supply_val.append(float(msg.fluid_pressure))
        elif topic == topics.VALVE_COMMAND:
            cmd_recv.append(int(recv))
            cmd_val.append(float(msg.data))
        elif topic == topics.SETPOINT:
            sp_recv.append(int(recv))
            sp_val.append(float(msg.data))
        elif topic == topics.CONTROLLER_DIAGNOSTICS:
            k = topics.label_stamp(msg.layout.dim[0].label) if len(msg.layout.dim) else None
            if k is not None and len(msg.data) > _DIAG_U:
                diag_u[k[0] * 1_000_000_000 + k[1]] = float(msg.data[_DIAG_U])
    missing = [t for t in REQUIRED_TOPICS if counts[t] == 0 and not (t == topics.VALVE_COMMAND and diag_u)]
    if missing:
        raise RecordingError(f"bag {source} has no messages on required topic{'s' if len(missing) > 1 else ''} "
                             f"{', '.join(missing)}")
    stamp = np.array(js_stamp, dtype=np.int64)
    recv = np.array(js_recv, dtype=np.int64)
    order = np.argsort(stamp, kind="stable")
    stamp, recv = stamp[order], recv[order]
    x_p = np.array(x_p)[order]
    x_v = np.array(x_v)[order]
    if stamp.size > 1 and np.any(np.diff(stamp) == 0):
        k = int(np.flatnonzero(np.diff(stamp) == 0)[0]) + 1
        raise RecordingError(f"bag {source}: two {topics.JOINT_STATES} messages with the same stamp "
                             f"t = {stamp[k] / 1e9:.9f} s (sample {k + 1})")
    p = {}
    ok = np.ones(stamp.size, dtype=bool)
    for topic, table in press.items():
        vals = np.array([table.get(int(s), np.nan) for s in stamp])
        p[topic] = vals
        ok &= np.array([int(s) in table for s in stamp], dtype=bool)
    if not ok.any():
        raise RecordingError(f"bag {source}: no {topics.JOINT_STATES} stamp has matching "
                             f"{topics.CHAMBER_1_PRESSURE} and {topics.CHAMBER_2_PRESSURE} stamps")
    first, last = int(np.argmax(ok)), int(ok.size - 1 - np.argmax(ok[::-1]))
    inner_bad = np.flatnonzero(~ok[first:last + 1])
    if inner_bad.size and strict:
        k = first + int(inner_bad[0])
        which = [t for t in press if int(stamp[k]) not in press[t]]
        raise RecordingError(f"bag {source}: no {' or '.join(which)} message with the stamp of sample {k + 1} "
                             f"(t = {stamp[k] / 1e9:.9f} s; {inner_bad.size} such samples)")
    keep = np.zeros(ok.size, dtype=bool)
    keep[first:last + 1] = ok[first:last + 1]
    stamp, recv, x_p, x_v = stamp[keep], recv[keep], x_p[keep], x_v[keep]
    p1 = p[topics.CHAMBER_1_PRESSURE][keep]
    p2 = p[topics.CHAMBER_2_PRESSURE][keep]
    u = _hold(np.array(cmd_recv, dtype=np.int64), np.array(cmd_val), recv, 0.0) if cmd_val else np.zeros(stamp.size)
    if diag_u:  # the command sent for each sample, where the controller's diagnostics say so
        sent = np.array([diag_u.get(int(s), np.nan) for s in stamp])
        u = np.where(np.isnan(sent), u, sent)
    x_ref = None
    if sp_val:
        x_ref = _hold(np.array(sp_recv, dtype=np.int64), np.array(sp_val), recv, None)
    p_s = None
    if supply_val:
        table = dict(zip(supply_stamp, supply_val))
        if all(int(s) in table for s in stamp):
            p_s = np.array([table[int(s)] for s in stamp])
        else:
            p_s = _hold(np.array(supply_recv, dtype=np.int64), np.array(supply_val), recv, None)
    rec = Recording(t=stamp / 1e9, u=u, x_v=x_v, x_p=x_p, p1=p1, p2=p2, x_ref=x_ref, p_s=p_s, source=source)
    if inner_bad.size:
        rec.warnings.append(f"{inner_bad.size} sample{'s' if inner_bad.size > 1 else ''} without both chamber "
                            "pressures (best-effort messages lost) dropped")
    return fill_short_gaps(rec, stamp)


MAX_FILLED_GAP = 10  # samples: a live graph's missed periods up to this long are filled (design page)


def fill_short_gaps(rec: Recording, stamp_ns: np.ndarray, max_missing: int = MAX_FILLED_GAP) -> Recording:
    """Fill the samples a live graph lost (a late period of plant_sim, a best-effort message dropped)
    where the stamps stay on the sampling grid: up to ``max_missing`` consecutive samples, measured
    signals linearly interpolated, ``u`` and ``x_ref`` held (what the plant held); a note in
    ``rec.warnings`` says how many. Longer gaps and off-grid steps are left for validation to report.

    Parameters
    ----------
    rec : Recording
        The recording (SI units).
    stamp_ns : numpy.ndarray
        Header stamps of its samples [ns].
    max_missing : int, optional
        Longest run of lost samples filled [samples].

    Returns
    -------
    Recording
        The recording with the gaps filled (``rec`` itself when there is nothing to fill).
    """
    if rec.n < 3:
        return rec
    steps = np.diff(stamp_ns)
    med = int(np.median(steps))
    if med <= 0:
        return rec
    k = np.rint(steps / med).astype(np.int64)
    on_grid = np.abs(steps - k * med) <= 0.01 * med
    fill = np.flatnonzero(on_grid & (k >= 2) & (k <= max_missing + 1))
    if not fill.size:
        return rec
    add = int((k[fill] - 1).sum())
    reps = np.ones(rec.n, dtype=np.int64)
    reps[fill] = k[fill]  # sample i, then k[i] - 1 missing ones before sample i + 1
    src = np.repeat(np.arange(rec.n), reps)  # the sample each output row is built from
    frac = np.concatenate([np.arange(r) / r for r in reps])  # its place between sample src and src + 1
    nxt = np.minimum(src + 1, rec.n - 1)

    def lerp(a):
        return a[src] + frac * (a[nxt] - a[src])

    t_ns = stamp_ns[src] + np.rint(frac * (stamp_ns[nxt] - stamp_ns[src])).astype(np.int64)
    out = Recording(t=t_ns / 1e9, u=rec.u[src], x_v=lerp(rec.x_v), x_p=lerp(rec.x_p), p1=lerp(rec.p1), p2=lerp(rec.p2),
                    x_ref=None if rec.x_ref is None else rec.x_ref[src], p_s=None if rec.p_s is None else lerp(rec.p_s),
                    source=rec.source)
    out.warnings = list(rec.warnings) + [f"{fill.size} short gap{'s' if fill.size > 1 else ''} ({add} missing sample"
                                         f"{'s' if add > 1 else ''}, at most {max_missing} in a row) filled by "
                                         "interpolation (u, x_ref held)"]
    return out


def read_rosbag(bag_dir, min_duration_s: float = 0.0, *, stroke: float = units.DEFAULT_STROKE,
                check_sampling: bool = True, check_units: bool = True, strict: bool = False,
                namespace: str | None = None) -> Recording:
    """Read a rosbag2 folder (MCAP or sqlite3) of one graph's topics as a validated :class:`Recording`
    (see module doc); ``namespace``: which graph, where the bag holds several. A live graph loses a
    best-effort message now and then: such samples are dropped and short gaps filled (warnings in
    ``rec.warnings``); ``strict``: refuse a bag with an incomplete sample instead.

    Parameters
    ----------
    bag_dir : str or os.PathLike
        Bag folder (or its ``metadata.yaml``).
    min_duration_s : float, optional
        Shortest accepted duration [s].
    stroke : float, optional
        Cylinder stroke [m], for the position unit check.
    check_sampling, check_units : bool, optional
        Run the uniform-sampling and the unit checks.
    strict : bool, optional
        Refuse a bag with an incomplete sample.
    namespace : str, optional
        The graph's namespace (None: the only one).

    Returns
    -------
    Recording
        The validated recording (SI units).

    Raises
    ------
    RecordingError
        One line naming the bag and the problem.
    """
    from rosbags.rosbag2 import Reader

    bag_dir = os.fspath(bag_dir)
    if not os.path.exists(bag_dir):
        raise RecordingError(f"bag folder not found: {bag_dir}")
    if not os.path.isfile(os.path.join(bag_dir, "metadata.yaml")):
        raise RecordingError(f"{bag_dir} is not a rosbag2 folder (no metadata.yaml)")
    try:
        with Reader(bag_dir) as reader:
            present = {c.topic for c in reader.connections}
            ns = bag_namespace(present, bag_dir, namespace)
            rel = {topics.absolute(r, ns): r for r in TOPIC_TYPES}
            missing = [topics.absolute(t, ns) for t in REQUIRED_TOPICS if topics.absolute(t, ns) not in present]
            if missing:
                raise RecordingError(
                    f"bag {bag_dir} lacks required topic{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
                    f"(has: {', '.join(sorted(present)) or 'nothing'})")
            conns = [c for c in reader.connections if c.topic in rel]
            for c in conns:
                if c.msgtype != TOPIC_TYPES[rel[c.topic]]:
                    raise RecordingError(f"bag {bag_dir}: topic {c.topic} has type {c.msgtype}, "
                                         f"expected {TOPIC_TYPES[rel[c.topic]]}")

            def gen():
                for conn, stamp, data in reader.messages(connections=conns):
                    yield rel[conn.topic], stamp, deserialize(data, conn.msgtype)

            rec = recording_from_messages(gen(), bag_dir, strict=strict)
    except RecordingError:
        raise
    except Exception as exc:  # rosbags ReaderError, corrupt database, ...
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise RecordingError(f"cannot read bag {bag_dir}: {msg}") from None
    validate_recording(rec, min_duration_s, stroke=stroke, check_sampling=check_sampling,
                       check_units=check_units)
    return rec

"""The demo over DDS: plant_sim (lockstep), friction_estimator and smc_controller as
separate processes, driven by the ``setpoint`` command.

:func:`run_graph_demo` runs a 20 mm step (``setpoint step``) for
``step_duration`` simulated seconds, then the thesis sine (20 mm, 0.5 rad/s,
pi/4; offset chosen so it starts at the step's target) via ``setpoint sine``
sampled on /clock, records joint_states and the controller diagnostics, and
returns the metrics of the in-process demo::

    {"step": {"settling_time_s", "overshoot_pct", "steady_state_error_m", "rms_error_m"},
     "sine": {"rms_error_m", "max_error_m"}}

Definitions: settling time = last time |x_p - target| exceeds 2 % of the
step size (from the step at t = 0); overshoot in % of the step size; steady
state error = mean |e| over the last second of the step; sine errors against
the analytic sine, after its first second.

Determinism: the driver holds plant_sim (``run_until``) while it publishes a
setpoint, so the step is in place at sample 0. The sine comes with
``/hydraulic/setpoint_trajectory`` (analytic derivatives), which the
controller extrapolates to each sample, so the run equals
``simulate_closed_loop`` of ``Sine(t0=step_duration)`` (before t0 that holds
the step target: the same raw step) to ~1.5e-6 m (``_run``:
``in_process_max_abs_diff_m``; ``sine_rms_ratio_graph_to_in_process``; before
the trajectory the graph's sine RMS was ~2x the in-process one).
:func:`replay` re-runs the recorded per-sample setpoints (or a reference array
with derivatives) through the same core objects in process (PlantSimulator +
FrictionEstimatorCore + ControllerCore, estimator before the law on each
sample). The recorder spins an EventsExecutor (with timeouts only).

Processes are started and stopped through :mod:`.processes` (shared with
``hydraulic-launch``, the benchmarks and the tests); the graph runs in
``namespace`` (default ``/hydraulic``). Lockstep speed: docs/developer/benchmarks.md
(``hydraulic-bench lockstep``).
"""
from __future__ import annotations

import dataclasses
import math
import os
import random
import sys
import tempfile
import time

import numpy as np

from ..control.references import THESIS_SINE, THESIS_STEP_SIZE
from ..exceptions import GraphError
from ..sim import metrics
from ..nodes.cdr import parse_float64_multiarray_raw, parse_joint_state_raw, parse_pressure_raw
from ..topics import DIAG, label_stamp
from .common import OneLineParser
from .processes import start_module, stop_all

START_TIMEOUT = 120.0  # s for a process to complete its start handshake before the run fails (one line; never retried)

STEP = THESIS_STEP_SIZE
SINE = {"amplitude": THESIS_SINE.amplitude, "omega": THESIS_SINE.omega, "phase": THESIS_SINE.phase}


def step_metrics(t, x, start: float, target: float, t_step: float = 0.0) -> dict:
    """:func:`hydraulic_ros.sim.metrics.step_metrics` of a step from ``start`` to ``target`` [m].

    Parameters
    ----------
    t : array_like
        Times [s].
    x : array_like
        Piston position [m].
    start, target : float
        Positions before and after the step [m].
    t_step : float, optional
        Time of the step [s].

    Returns
    -------
    dict
        Settling time [s], overshoot [%], errors [m].
    """
    return metrics.step_metrics(t, x, target, target - start, t_step=t_step)


def sine_metrics(t, x, ref) -> dict:
    """:func:`hydraulic_ros.sim.metrics.tracking_metrics` after the sine's first second.

    Parameters
    ----------
    t : array_like
        Times [s].
    x, ref : array_like
        Position and reference [m].

    Returns
    -------
    dict
        ``rms_error_m``, ``max_error_m`` [m].
    """
    return metrics.tracking_metrics(t, x, ref, skip_s=1.0)


def sine_reference(t, t0: float, offset: float):
    """The thesis sine (:data:`~hydraulic_ros.control.references.THESIS_SINE`) with ``offset`` [m] from ``t0`` [s].

    Parameters
    ----------
    t : array_like
        Times [s].
    t0 : float
        Start of the sine [s].
    offset : float
        Offset [m].

    Returns
    -------
    numpy.ndarray
        x_d [m].
    """
    return dataclasses.replace(THESIS_SINE, offset=offset, t0=t0).value(t)


def sine_derivatives(t, t0: float, offset: float):
    """(n, 4): the thesis sine and its first three derivatives at t (started at t0).

    Parameters
    ----------
    t : array_like
        Times [s].
    t0 : float
        Start of the sine [s].
    offset : float
        Offset [m].

    Returns
    -------
    numpy.ndarray
        (n, 4): x_d [m], x_d' [m/s], x_d'' [m/s^2], x_d''' [m/s^3].
    """
    return dataclasses.replace(THESIS_SINE, offset=offset, t0=t0).derivatives(t)


def in_process_metrics(params=None, gains=None, step_duration: float = 4.0, sine_duration: float = 12.0,
                       start: float = 0.05, n_sub: int = 2) -> dict:
    """The same metrics from :func:`simulate_closed_loop` (analytic references).

    Parameters
    ----------
    params : PlantParameters, optional
        Plant (None: the default).
    gains : SlidingModeGains, optional
        Gains (None: the demo's).
    step_duration, sine_duration : float, optional
        Lengths of the step and sine parts [s].
    start : float, optional
        Start position [m].
    n_sub : int, optional
        Integrator substeps per sample.

    Returns
    -------
    dict
        Step and sine metrics (times [s], errors [m]).
    """
    from ..control.references import Sine, Step
    from ..model.parameters import load_parameters
    from ..sim.closed_loop import simulate_closed_loop

    params = params or load_parameters()
    gains = gains or default_gains()
    r = simulate_closed_loop(params, gains, Step(start, STEP), step_duration, n_sub=n_sub)
    step = step_metrics(r.t, r["x_p_true"], start, start + STEP)
    offset = start + STEP - SINE["amplitude"] * math.sin(SINE["phase"])
    s = simulate_closed_loop(params, gains, Sine(offset=offset, **SINE), sine_duration, n_sub=n_sub)
    # the graph demo's whole run in one call: a Sine with t0 = step_duration holds x_d(t0) = start + STEP
    # (derivatives 0) before t0, which is the raw step from ``start``; then the sine with analytic derivatives
    w = simulate_closed_loop(params, gains, Sine(offset=offset, t0=step_duration, **SINE), step_duration + sine_duration,
                             initial_position=start, n_sub=n_sub)
    mw = w.t >= step_duration
    return {"step": step, "sine": sine_metrics(s.t, s["x_p_true"], s["x_ref"]), "_step_result": r, "_sine_result": s,
            "sine_after_step": sine_metrics(w.t[mw], w["x_p_true"][mw], w["x_ref"][mw]), "_whole_result": w}


def default_gains():
    """The gains smc_controller starts with (its parameter table's defaults)."""
    from ..nodes.smc_controller import default_gains as controller_default_gains

    return controller_default_gains()


def replay(setpoints, start: float = 0.05, params=None, gains_schedule=None, dt: float = 1e-3, n_sub: int = 2,
           estimator=None, references=None):
    """In-process twin of the lockstep graph: per sample k, measure -> estimator -> law with
    ``setpoints[k]`` held (derivatives 0) -> plant advances dt. ``references``: an (n, 4) array of
    (x_d and its first three derivatives) per sample used instead (the controller with a setpoint trajectory);
    ``gains_schedule``: {k: gains} from sample k on. Returns (x_p per sample, u per sample).

    Parameters
    ----------
    setpoints : array_like
        Setpoint per sample [m].
    start : float, optional
        Start position [m].
    params : PlantParameters, optional
        Plant (None: the default).
    gains_schedule : dict, optional
        Sample index -> gains.
    dt : float, optional
        Sample interval [s].
    n_sub : int, optional
        Integrator substeps per sample.
    estimator : numpy.ndarray, optional
        Estimator configuration.
    references : numpy.ndarray, optional
        (n, 4) references [m, m/s, m/s^2, m/s^3].

    Returns
    -------
    tuple of numpy.ndarray
        (x_p [m], u [V]) per sample.
    """
    from ..control.runtime import ControllerCore, FrictionEstimatorCore
    from ..model.parameters import load_parameters
    from ..model.plant import P1, P2, XP
    from ..sim.integrator import PlantSimulator

    params = params or load_parameters()
    sched = dict(gains_schedule or {0: default_gains()})
    sim = PlantSimulator(params, position=start, n_sub=n_sub)
    est = FrictionEstimatorCore(params, dt, **(estimator or {}))
    ctl = ControllerCore(params, sched[0])
    n = len(setpoints)
    xs, us = np.zeros(n), np.zeros(n)
    for k in range(n):
        if k in sched:
            ctl.set_gains(sched[k])
        y = sim.state
        xs[k] = y[XP]
        e = est.update(y[XP], y[P1], y[P2])
        ref = (setpoints[k], 0.0, 0.0, 0.0) if references is None else tuple(references[k])
        out = ctl.compute(y[XP], y[P1], y[P2], e, ref)
        us[k] = out.u
        sim.step(out.u, dt)
    return xs, us


# --- the lockstep graph -----------------------------------------------------------------------
class LockstepGraph:
    """plant_sim (lockstep, held at t = 0) + friction_estimator + smc_controller, and a recorder.

    ``run_to(t)`` lets the simulation run to simulated time t and waits for it;
    ``setpoint(...)`` runs the setpoint command; ``set_param(node, name, value)``.
    Recorded per sample: ``x_p[stamp]``, ``x_v[stamp]``, ``p1[stamp]``, ``p2[stamp]`` (what plant_sim
    publishes: the measurements) and ``diag[stamp]`` (DIAGNOSTICS_FIELDS); :meth:`recording` gives them
    as a :class:`~hydraulic_ros.recording.Recording` (the design page's columns).
    """

    def __init__(self, log_dir: str | None = None, controller_params: dict | None = None, plant_params: dict | None = None,
                 params_file: str | None = None, timeout: float = 60.0, low_latency: bool = True,
                 namespace: str | None = None, with_estimator: bool = True):
        import rclpy
        from rclpy.experimental import EventsExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock as ClockMsg
        from sensor_msgs.msg import FluidPressure, JointState
        from std_msgs.msg import Float64, Float64MultiArray

        from .. import topics
        from ..nodes.qos import CLOCK_QOS, SETPOINT_LATCHED_QOS, reader_matched

        self.log_dir = log_dir or tempfile.mkdtemp(prefix="hydraulic_graph_")
        self.timeout = timeout
        self.namespace = "/" + (namespace or topics.DEFAULT_NAMESPACE).strip("/")
        self.procs = []
        self.x_p: dict = {}
        self.x_v: dict = {}
        self.p1: dict = {}
        self.p2: dict = {}
        self.diag: dict = {}
        self.clock = 0.0
        self.last_key = None
        self.running_wall_s = 0.0  # wall time spent inside run_to (simulation running), for the speed figure
        # lockstep is a chain of DDS wake-ups: hold the PM QoS wake-up latency at 0 while the graph runs
        # (nodes.realtime.CpuWakeupLatency; ~2x faster on this KVM guest; no effect where not permitted)
        from ..nodes.realtime import CpuWakeupLatency

        self._latency = CpuWakeupLatency(0)
        # a lockstep graph owns /clock of its ROS domain: without ROS_DOMAIN_ID set it runs in a domain of its
        # own (a second graph, another user's nodes or a test in the default domain cannot cross-talk with it)
        self.domain_id = int(os.environ.get("ROS_DOMAIN_ID") or random.SystemRandom().randint(101, 232))
        self._env = {"ROS_DOMAIN_ID": str(self.domain_id)}
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        try:
            self.low_latency = bool(low_latency) and self._latency.__enter__()
            self.node = rclpy.create_node("graph_demo_recorder", namespace=self.namespace, context=self.context)
            self.ex = EventsExecutor(context=self.context)  # spin_once/spin_until_future_complete with timeouts only
            self.ex.add_node(self.node)
            # reliable: a sample the recorder missed is repaired from the publishers' history (qos.STREAM_QOS);
            # deep: on a busy machine this Python recorder falls behind the graph for a whole run, and a
            # keep-last queue then drops the oldest samples (measured with depth 5000: 18-105 diagnostics
            # in a row at the start of a 16 s run); 60000 holds 40 s at 1.5x real time
            deep = QoSProfile(depth=60000, reliability=ReliabilityPolicy.RELIABLE)
            # raw (CDR) subscriptions, parsed with struct (nodes/cdr.py): a recorder that deserialises
            # ~6000 messages per simulated second falls behind and loses best-effort bursts
            self.node.create_subscription(JointState, topics.JOINT_STATES, self._on_js, deep, raw=True)
            for topic, store in ((topics.CHAMBER_1_PRESSURE, self.p1), (topics.CHAMBER_2_PRESSURE, self.p2)):
                self.node.create_subscription(FluidPressure, topic, _pressure_recorder(store), deep, raw=True)
            self.node.create_subscription(Float64MultiArray, topics.CONTROLLER_DIAGNOSTICS, self._on_diag, deep, raw=True)
            self.node.create_subscription(ClockMsg, topics.CLOCK, self._on_clock, CLOCK_QOS)
            # hold() publishes setpoints itself, transient local as `setpoint step` does: the controller opens a
            # transient-local reader for this publisher (qos.LatchedInput) and keeps it until its first sample,
            # so the start handshake below cannot be missed
            self._pub_setpoint = self.node.create_publisher(Float64, topics.SETPOINT, SETPOINT_LATCHED_QOS)
            # without the friction_estimator node (the controller owns its estimator; that node only
            # serves plots and recordings) plant_sim advances on the command alone
            pp = {"clock_mode": "lockstep", "run_until": 0.0, **({} if with_estimator else
                                                                  {"lockstep_wait_for_estimate": False}),
                  **(plant_params or {})}
            files = [params_file] if params_file else []
            nodes = [("plant_sim", pp)] + ([("friction_estimator", {"use_sim_time": True})] if with_estimator else [])
            for module, params in nodes + [("smc_controller", {"use_sim_time": True, **(controller_params or {})})]:
                self.procs.append(start_module(f"hydraulic_ros.nodes.{module}", params=params, params_files=files,
                                               namespace=self.namespace, log_dir=self.log_dir, die_with_parent_=True,
                                               env=self._env))
            n = self.node
            ok = self.spin_until(lambda: n.count_subscribers(topics.JOINT_STATES) >= 2 + with_estimator
                                 and n.count_subscribers(topics.FRICTION_ESTIMATE) >= with_estimator
                                 and n.count_subscribers(topics.VALVE_COMMAND) >= 1
                                 and n.count_publishers(topics.VALVE_COMMAND) >= 1
                                 and n.count_publishers(topics.FRICTION_ESTIMATE) >= with_estimator, timeout)
            if not ok:
                raise GraphError("graph did not come up: " + self._died())
            # the setpoint handshake: the controller has discovered this publisher (its transient-local reader
            # for it is matched). Then its volatile reader is matched too (both are matched when its participant
            # discovers the writer), so every later hold() is delivered; the first reaches the transient-local one
            if not self.spin_until(lambda: reader_matched(n, self._pub_setpoint, durability=SETPOINT_LATCHED_QOS.durability),
                                   timeout):
                raise GraphError("smc_controller did not open its transient-local setpoint reader: " + self._died())
            self.spin_for(0.5)  # plant_sim's first sample may still be lost if sent now (it is re-sent, and counted)
        except BaseException:
            self.close()
            raise

    def _died(self) -> str:
        return "; ".join(f"{p.name}: {p.output().strip().splitlines()[-1:] }" for p in self.procs)

    # recorder
    def _on_js(self, b) -> None:
        sec, ns, _, pos, _, _ = parse_joint_state_raw(b)
        k = (sec, ns)
        self.x_p[k] = pos[0]
        if len(pos) > 1:
            self.x_v[k] = pos[1]

    def _on_diag(self, b) -> None:
        label, data = parse_float64_multiarray_raw(b)
        k = label_stamp(label) if label else None
        if k is not None:
            self.diag[k] = list(data)
            if self.last_key is None or k > self.last_key:
                self.last_key = k

    def _on_clock(self, m) -> None:
        self.clock = max(self.clock, m.clock.sec + m.clock.nanosec * 1e-9)

    # spinning
    def spin_for(self, s: float) -> None:
        """Spin the graph's executor for ``s`` [s] of wall time."""
        end = time.monotonic() + s
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.005)

    def spin_until(self, pred, timeout: float) -> bool:
        """Spin until ``pred()`` is true or ``timeout`` [s] of wall time passed; returns the last ``pred()``."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            self.ex.spin_once(timeout_sec=0.005)
        return bool(pred())

    # control of the run
    def node_name(self, node: str) -> str:
        """The full name of one of the graph's nodes (``plant_sim`` -> ``/hydraulic/plant_sim``)."""
        return node if node.startswith("/") else f"{self.namespace}/{node}"

    def set_param(self, node: str, name: str, value):
        """Set one parameter of a graph node (e.g. ``"plant_sim"``); returns (successful, reason)."""
        from .param import set_parameters

        return set_parameters(self.node, self.node_name(node), {name: value}, timeout=10.0, executor=self.ex)[0]

    def get_param(self, node: str, name: str):
        """Value of one parameter of a graph node (SI units, as its parameter table)."""
        from .param import get_parameters

        return get_parameters(self.node, self.node_name(node), [name], timeout=10.0, executor=self.ex)[name]

    def run_to(self, t_end: float, dt: float = 1e-3) -> None:
        """Run the lockstep graph to simulated time ``t_end``.

        Parameters
        ----------
        t_end : float
            Simulated end time [s] (``plant_sim``'s ``run_until``).
        dt : float, optional
            Sample interval [s]; the run is done when the diagnostics of the last sample before
            ``t_end`` arrived.

        Raises
        ------
        GraphError
            If ``plant_sim`` refuses ``run_until`` or the run stalls.
        """
        ok, reason = self.set_param("plant_sim", "run_until", float(t_end))
        if not ok:
            raise GraphError(f"plant_sim refused run_until: {reason}")
        last = (int(round(t_end / dt)) - 1) * dt
        wall = max(self.timeout, 10.0 * t_end)
        t0 = time.monotonic()
        # done when the last sample's diagnostics are in, or (that message lost) when plant_sim,
        # paused at t_end, says so on /clock (10 Hz while paused); then the diagnostics still on
        # their way (a reliable repair comes late) get a moment to arrive
        done = lambda: self.last_key is not None and self.last_key >= _key(last)  # noqa: E731
        if not self.spin_until(lambda: done() or self.clock >= t_end - 0.5 * dt, wall):
            raise GraphError(f"lockstep run stalled at t = {self.clock:g} s: " + self._died())
        if not done():
            self.spin_until(done, 30.0)  # a recorder behind the graph catches up from the writers' history
        self.running_wall_s += time.monotonic() - t0
        self.spin_for(0.05)

    def hold(self, x: float, timeout: float = START_TIMEOUT) -> None:
        """Publish the setpoint ``x`` [m] from the recorder node (what ``setpoint step`` does, without
        starting a process) and wait until the controller has acknowledged it (reliable: it is in the
        controller's reader before the next sample exists; the handshake of ``__init__`` made sure the
        controller's readers are matched to this publisher). Raises GraphError otherwise."""
        from rclpy.duration import Duration
        from std_msgs.msg import Float64

        self._pub_setpoint.publish(Float64(data=float(x)))
        if not self._pub_setpoint.wait_for_all_acked(Duration(seconds=timeout)):
            raise GraphError(f"setpoint {x:g} m was not acknowledged by smc_controller within {timeout:g} s")

    def start_sine(self, args, timeout: float = START_TIMEOUT):
        """Start ``setpoint sine ARGS`` on sim time and wait for its start handshake: the controller's
        transient-local trajectory reader acknowledged the first samples (``nodes/setpoint.py``), which
        the process logs (:data:`~hydraulic_ros.nodes.setpoint.SINE_STARTED`). One try: a process that
        exits, or has not completed the handshake after ``timeout`` s, fails the run (GraphError naming
        its last line). Returns the process."""
        from ..nodes.setpoint import SINE_STARTED

        sine = self.setpoint(["sine", *args], sim_time=True, wait=False)
        if sine.wait_for_output(SINE_STARTED, timeout):
            return sine
        out = sine.output().strip().splitlines()
        sine.stop()
        raise GraphError(f"setpoint sine did not complete its start handshake within {timeout:g} s"
                         + (f": {out[-1]}" if out else " (it printed nothing; logs in the log folder)"))

    def setpoint(self, args, sim_time: bool = False, wait: bool = True):
        """Start the ``setpoint`` command in the graph's namespace.

        Parameters
        ----------
        args : list of str
            Its arguments, e.g. ``["step", "--target", "0.07"]`` (positions [m]).
        sim_time : bool, optional
            Run it on simulated time (``use_sim_time``).
        wait : bool, optional
            Wait up to 30 s for it to end.

        Returns
        -------
        ChildProcess
            The process.

        Raises
        ------
        GraphError
            If it was waited for and failed (with its last output line).
        """
        p = start_module("hydraulic_ros.nodes.setpoint", args=args, params={"use_sim_time": True} if sim_time else None,
                         namespace=self.namespace, log_dir=self.log_dir, name="setpoint", die_with_parent_=True,
                         env=self._env)
        self.procs.append(p)
        if wait:
            end = time.monotonic() + 30.0
            while p.proc.poll() is None and time.monotonic() < end:
                self.ex.spin_once(timeout_sec=0.01)
            if p.proc.returncode != 0:
                raise GraphError(f"setpoint {' '.join(args)} failed: {p.output().strip().splitlines()[-1:]}")
        return p

    def series(self, dt: float = 1e-3):
        """(t, x_p, setpoint, u) over consecutive samples from 0 (missing diagnostics forward-filled)."""
        last = self.last_key
        n = int(round((last[0] + last[1] * 1e-9) / dt)) + 1 if last else 0
        t = np.arange(n) * dt
        x, sp, u = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
        for i in range(n):
            k = _key(t[i])
            if k in self.x_p:
                x[i] = self.x_p[k]
            d = self.diag.get(k)
            if d is not None:
                sp[i], u[i] = d[DIAG["setpoint_m"]], d[DIAG["u_V"]]
        for a in (x, sp, u):
            _ffill(a)
        return t, x, sp, u

    def recording(self, t_from: float, t_to: float, dt: float = 1e-3, source: str = "lockstep graph"):
        """The recorded samples with stamps in [t_from, t_to) as a Recording (t from 0): u and x_ref
        from the controller's diagnostics of each sample. A sample the recorder still lacks (its
        reliable queue repairs what DDS dropped, but not what the writers' history no longer holds)
        is interpolated from its neighbours and counted in ``sampling["interpolated"]`` (a run of
        more than 10 lost samples raises: the recording would misrepresent the run)."""
        from ..recording import Recording

        n = int(round((t_to - t_from) / dt))
        t = t_from + np.arange(n) * dt
        cols = {c: np.full(n, np.nan) for c in ("u", "x_v", "x_p", "p1", "p2", "x_ref")}
        for i in range(n):
            k = _key(t[i])
            for c, store in (("x_p", self.x_p), ("x_v", self.x_v), ("p1", self.p1), ("p2", self.p2)):
                if k in store:
                    cols[c][i] = store[k]
            d = self.diag.get(k)
            if d is not None:
                cols["u"][i], cols["x_ref"][i] = d[DIAG["u_V"]], d[DIAG["setpoint_m"]]
        lost = 0
        for c, a in cols.items():
            bad = np.isnan(a)
            if bad.all():
                raise GraphError(f"recorder got no {c} samples in {t_from:g}..{t_to:g} s")
            if bad.any():
                edges = np.flatnonzero(np.diff(np.concatenate(([0], bad.astype(np.int8), [0]))))
                run = int(np.max(edges[1::2] - edges[::2]))  # longest run of lost samples
                if run > 10:
                    raise GraphError(f"recorder lost {run} {c} samples in a row in {t_from:g}..{t_to:g} s")
                a[bad] = np.interp(t[bad], t[~bad], a[~bad])
                lost = max(lost, int(bad.sum()))
        rec = Recording(t=t - t_from, source=source, **cols)
        rec.sampling["interpolated"] = lost
        return rec

    def close(self) -> dict:
        """Stop the graph's processes and shut down the local node; returns their exit codes by name."""
        codes = stop_all(self.procs)
        self._latency.release()
        try:
            self.ex.shutdown()
            self.node.destroy_node()
        except Exception:  # noqa: BLE001
            pass
        self.context.try_shutdown()
        return codes

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _pressure_recorder(store: dict):
    def on_pressure(b) -> None:
        sec, ns, pa = parse_pressure_raw(b)
        store[(sec, ns)] = pa
    return on_pressure


def _key(t: float) -> tuple[int, int]:
    ns = int(round(t * 1e9))
    return (ns // 1_000_000_000, ns % 1_000_000_000)


def _ffill(a) -> None:
    last = np.nan
    for i in range(a.size):
        if np.isnan(a[i]):
            a[i] = last
        else:
            last = a[i]


def run_graph_demo(out_dir: str | None = None, step_duration: float = 4.0, sine_duration: float = 12.0,
                   start: float = 0.05, params_file: str | None = None, compare: bool = True,
                   low_latency: bool = True) -> dict:
    """Run the lockstep graph demo; returns the metric dict (plus ``"_run"`` details).
    ``low_latency``: hold the CPU wake-up latency request while the graph runs (see LockstepGraph).

    Parameters
    ----------
    out_dir : str, optional
        Folder of the recording and figures.
    step_duration, sine_duration : float, optional
        Lengths of the step and sine parts [s].
    start : float, optional
        Start position [m].
    params_file : str, optional
        Plant parameter file.
    compare : bool, optional
        Also run the in-process twin and compare.
    low_latency : bool, optional
        Hold the wake-up latency request.

    Returns
    -------
    dict
        Metrics (times [s], errors [m]).

    Raises
    ------
    GraphError
        If the graph fails.
    """
    t_wall = time.monotonic()
    log_dir = out_dir or tempfile.mkdtemp(prefix="hydraulic_graph_")
    os.makedirs(log_dir, exist_ok=True)
    target = start + STEP
    offset = target - SINE["amplitude"] * math.sin(SINE["phase"])
    with LockstepGraph(log_dir, plant_params={"initial_position": start}, params_file=params_file,
                       low_latency=low_latency) as g:
        g.setpoint(["step", "--target", repr(target)])  # exits once the controller acknowledged it
        g.run_to(step_duration)
        g.start_sine(["--amplitude", repr(SINE["amplitude"]), "--omega", repr(SINE["omega"]), "--phase",
                      repr(SINE["phase"]), "--offset", repr(offset), "--duration", repr(sine_duration), "--rate", "1000"])
        g.run_to(step_duration + sine_duration)
        t, x, sp, u = g.series()
        running_wall_s = g.running_wall_s
        low_latency_held = g.low_latency
        codes = g.close()
    t_wall = time.monotonic() - t_wall
    ms = t < step_duration
    metrics = {"step": step_metrics(t[ms], x[ms], start, target),
               "sine": sine_metrics(t[~ms], x[~ms], sine_reference(t[~ms], step_duration, offset))}
    run = {"wall_time_s": t_wall, "sim_time_s": float(t[-1] + 1e-3), "samples": int(t.size),
           "real_time_factor": float((t[-1] + 1e-3) / t_wall),
           # simulated s per wall s while the simulation runs (without process start-up and setpoint driving)
           "lockstep_real_time_factor": float((t[-1] + 1e-3) / running_wall_s) if running_wall_s > 0 else float("nan"),
           "cpu_wakeup_latency_held": low_latency_held,
           "exit_codes": codes, "log_dir": log_dir}
    if compare:
        # the controller's reference per sample: the held step, then the analytic sine with its derivatives
        # (what it extrapolates from /hydraulic/setpoint_trajectory; the recorded x_d = sp must agree)
        refs = np.column_stack([sp, np.zeros((sp.size, 3))])
        refs[~ms] = sine_derivatives(t[~ms], step_duration, offset)
        run["reference_max_abs_diff_m"] = float(np.max(np.abs(refs[~ms, 0] - sp[~ms]))) if (~ms).any() else 0.0
        xs, _ = replay(sp, start=start, references=refs)
        run["replay_max_abs_diff_m"] = float(np.max(np.abs(xs - x)))
        ip = in_process_metrics(step_duration=step_duration, sine_duration=sine_duration, start=start)
        run["in_process"] = {"step": ip["step"], "sine": ip["sine"]}
        run["replay_metrics"] = {"step": step_metrics(t[ms], xs[ms], start, target),
                                 "sine": sine_metrics(t[~ms], xs[~ms], sine_reference(t[~ms], step_duration, offset))}
        # against simulate_closed_loop of the same run (step, then the analytic Sine from the step's end state)
        xw = ip["_whole_result"]["x_p_true"]
        n = min(xw.size, x.size)
        run["in_process"]["sine_after_step"] = ip["sine_after_step"]
        run["in_process_max_abs_diff_m"] = float(np.max(np.abs(xw[:n] - x[:n])))
        run["sine_rms_ratio_graph_to_in_process"] = metrics["sine"]["rms_error_m"] / ip["sine_after_step"]["rms_error_m"]
    metrics["_run"] = run
    metrics["_series"] = {"t": t, "x_p": x, "setpoint": sp, "u": u}
    if out_dir:
        _write_outputs(out_dir, t, x, sp, u, step_duration, offset)
    return metrics


def _write_outputs(out_dir, t, x, sp, u, step_duration, offset) -> None:
    path = os.path.join(out_dir, "graph_demo.csv")
    np.savetxt(path, np.column_stack([t, x, sp, u]), delimiter=",", header="t,x_p,setpoint,u", comments="")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except Exception:  # noqa: BLE001 - plots are optional
        return
    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    ax[0].plot(t, sp * 1e3, label="setpoint (held samples)")
    ax[0].plot(t, x * 1e3, label="x_p (plant_sim, lockstep)")
    ax[0].set_ylabel("mm")
    ax[0].legend()
    ax[1].plot(t, u)
    ax[1].set_ylabel("u [V]")
    ax[1].set_xlabel("simulated time [s]")
    fig.suptitle("node graph over DDS: 20 mm step, then the thesis sine")
    fig.savefig(os.path.join(out_dir, "graph_demo.png"), dpi=100)
    plt.close(fig)


def main(args=None) -> int:
    """Entry point of ``hydraulic-graph-demo``: run the lockstep graph demo, print its metrics as JSON."""
    import json

    ap = OneLineParser(prog="hydraulic-graph-demo")
    ap.add_argument("--out", default=None)
    ap.add_argument("--json", action="store_true")
    o = ap.parse_args(args)
    m = run_graph_demo(o.out)
    m.pop("_series")
    print(json.dumps(m, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())

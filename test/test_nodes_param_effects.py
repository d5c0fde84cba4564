"""Every writable parameter of every node, set at run time, takes effect (issue 12: "accepted and then
ignored" is a bug). In process: each node is built in a private rclpy context and its parameters are set
through ``set_parameters`` (the same callbacks the parameter services call); each test covers its node's
whole table (a parameter added to a table without a check here fails ``test_*_covers_its_table``).

Effects are judged on behaviour: the controller's command equals that of a fresh ControllerCore built
with the new values (and differs from the old one), the estimator's output that of a fresh estimator,
plant_sim's trajectory that of a fresh PlantSimulator, the bridge's output what BridgeSafety gives."""
import dataclasses
import math
import time

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

import rosutil  # noqa: F401 - isolated ROS_DOMAIN_ID
from hydraulic_ros.drivers.auth import Authenticator
from hydraulic_ros.control.runtime import ControllerCore, FrictionEstimate, FrictionEstimatorCore
from hydraulic_ros.model.parameters import PARAMETER_NAMES, PlantParameters, load_parameters
from hydraulic_ros.model.plant import XV
from hydraulic_ros.nodes import friction_estimator as fe_mod
from hydraulic_ros.nodes import hardware_bridge as hb_mod
from hydraulic_ros.nodes import plant_sim as ps_mod
from hydraulic_ros.nodes import smc_controller as sc_mod
from hydraulic_ros.model.sensors import SensorArtefacts
from hydraulic_ros.sim.integrator import PlantSimulator

PLANT = load_parameters()


@pytest.fixture(scope="module")
def ctx():
    c = rclpy.Context()
    rclpy.init(context=c)
    yield c
    c.try_shutdown()


def new_value(entry, current):
    """A valid value different from ``current`` for a table entry."""
    if entry.type is bool:
        return not current
    if entry.choices:
        return next(c for c in entry.choices if c != current)
    if entry.type is str:
        return current + "_x" if current else "x"
    if entry.type is int:
        v = current + 1
        return v if entry.high is None or v <= entry.high else current - 1
    v = current * 1.25 if current else (0.5 if entry.high is None else min(0.5, 0.5 * entry.high))
    if entry.high is not None and v > entry.high:
        v = 0.5 * (current + (entry.low or 0.0))
    return float(v)


def set_ok(node, name, value):
    r = node.set_parameters([Parameter(name, value=value)])[0]
    assert r.successful, (name, value, r.reason)


def plant_model_value(name, params):
    """A new valid value of a plant constant (geometry kept consistent)."""
    v = params[name]
    if name == "rod_diameter":
        return 0.9 * v
    if name == "tank_pressure":
        return 1e4
    if name == "asymmetry_ratio":
        return 1.2
    if name in ("leakage_coefficient", "supply_droop", "air_fraction", "friction_position_gradient",
                "friction_drift_rate", "deadband_width", "valve_delay"):
        return {"leakage_coefficient": 1e-12, "supply_droop": 1e9, "air_fraction": 0.01,
                "friction_position_gradient": 0.5, "friction_drift_rate": 0.01, "deadband_width": 0.1,
                "valve_delay": 0.002}[name]
    if name == "gravity":
        return 9.0
    if name == "leakage_turbulent_coefficient":
        return 1.2e-9  # the size of the shared set's c6 (a turbulent leak)
    structural = {"line_resistance": 1.5e9, "friction_pressure_coefficient": 5e-5, "load_mass": 0.2,
                  "underlap_width": 0.35, "beta_drift_rate": -0.003, "alpha2_drift_rate": -0.01,
                  "leakage_drift_rate": 3e-14}  # the shared set's s03-s08 sizes
    if name in structural:
        return structural[name]
    return 1.1 * v if v else 1.0


def clear_overlap(node, name):
    """Before the underlap is set: an overlapped spool (deadband, set earlier in the loop) cannot be underlapped."""
    if name == "underlap_width":
        set_ok(node, "deadband_width", 0.0)


# --- smc_controller ------------------------------------------------------------------------------
_P1, _P2 = PLANT.rest_pressures()
_DRIVE = _P1 * PLANT.area_1 - _P2 * PLANT.area_2 - PLANT["mass"] * PLANT["gravity"]
SAMPLE = dict(x_p=0.0701, p1=_P1, p2=_P2)
EST = FrictionEstimate(0.0701, 0.004, 1e-6, 2e-4, _DRIVE, _DRIVE)  # at rest in the force balance: acc 0
REF = (0.0702, 0.001, 0.0, 0.0)  # 0.1 mm off: s = -0.02 inside the boundary layer (sat and sgn differ), u 0.68 V


def command(core):
    return core.compute(SAMPLE["x_p"], SAMPLE["p1"], SAMPLE["p2"], EST, REF)


def test_smc_controller_every_writable_parameter_takes_effect(ctx):
    node = sc_mod.SmcController(context=ctx)
    checked = set()
    try:
        v = node.params_binding.values
        # gains (every SlidingModeGains field, whatever it is called): the command is the new gains' command
        for e in (e for e in sc_mod.PARAMS if e.rebuild == "gains"):
            before = command(node.core).u_robust, command(node.core).u
            value = new_value(e, v[e.name])
            set_ok(node, e.name, value)
            want = ControllerCore(node.params, sc_mod.build_gains(v))
            assert getattr(node.gains, e.name) == value
            assert dataclasses.asdict(command(node.core)) == dataclasses.asdict(command(want)), e.name
            assert (command(node.core).u_robust, command(node.core).u) != before, e.name
            checked.add(e.name)
        # the plant model: the law and the controller's own estimator run on the new parameters
        for name in PARAMETER_NAMES:
            clear_overlap(node, name)
            new = node.params.replace(**{name: plant_model_value(name, node.params)})
            set_ok(node, name, new[name])
            assert np.array_equal(node.core.P, new.to_array()) and np.array_equal(node.estimator.P, new.to_array()), name
            checked.add(name)
        set_ok(node, "mass", 0.8)  # and one that changes the command visibly
        assert command(node.core).u_linear != command(ControllerCore(node.params.replace(mass=0.5), node.gains)).u_linear
        # the estimator: the controller's own estimate follows the new settings
        xs = 0.07 + 1e-3 * np.sin(np.arange(200) * 0.05)
        for name, value in (("velocity_estimator", "filtered_derivative"), ("velocity_filter_time_constant", 0.2),
                            ("velocity_estimator", "observer"), ("observer_bandwidth", 60.0)):
            set_ok(node, name, value)
            node.estimator.reset()
            ref = FrictionEstimatorCore(node.params, 1e-3, v["velocity_estimator"], v["observer_bandwidth"],
                                        v["velocity_filter_time_constant"])
            got = [node.estimator.update(x, 4e5, 6e5) for x in xs]
            assert [e.velocity for e in got] == [ref.update(x, 4e5, 6e5).velocity for x in xs], name
            checked.add(name)
        # timing
        set_ok(node, "stale_timeout_periods", 40)
        assert node._stale_timer.timer_period_ns == pytest.approx(0.5 * 40 * 1e-3 * 1e9)
        node._last_key, node._t_sample = (1, 0), 100.0  # injected monotonic clock: 30 ms later is stale at 10, not 40
        sent = []
        node.pub_cmd.publish = sent.append
        node._stale_check(now=100.03)
        assert sent == [] and not node.stale
        node._stale_check(now=100.041)
        assert len(sent) == 1 and node.stale and node.stale_cycles == 1
        sent.clear()
        checked.add("stale_timeout_periods")
        # late samples (injected system clock): 4 ms old is on time at the default 5 periods, late at 3
        assert node._hold == 20  # the stale cycle above started the hold (overrun_hold_periods)
        node._hold = 0
        assert not node._overrun((50, 0), now_ns=50 * 10**9 + 4_000_000)
        set_ok(node, "max_sample_age_periods", 3.0)
        set_ok(node, "overrun_hold_periods", 2)
        assert node._overrun((50, 1_000_000), now_ns=50 * 10**9 + 5_000_000) and node.late_cycles == 1
        assert node.skipped_cycles == 0  # consecutive stamps
        # on time again (1 ms old), but 0 V is held for 2 on-time samples
        assert [node._overrun((50, k * 1_000_000), now_ns=50 * 10**9 + (k + 1) * 1_000_000) for k in (2, 3, 4)] == [
            True, False, False]
        assert not node._overrun((50, 8_000_000), now_ns=50 * 10**9 + 8_000_000)  # a gap is not age: on time
        assert node.skipped_cycles == 3 and node.late_cycles == 1  # 5, 6 and 7 ms never came
        assert node._overrun((50, 9_000_000), now_ns=50 * 10**9 + 13_000_000) and node.late_cycles == 2  # 4 ms old
        set_ok(node, "overrun_hold_periods", 0)
        assert not node._overrun((50, 10_000_000), now_ns=50 * 10**9 + 10_000_000)  # no hold: the law again
        set_ok(node, "max_sample_age_periods", 5.0)
        set_ok(node, "overrun_hold_periods", 20)
        node._prev_ns, node._hold = None, 0
        checked |= {"max_sample_age_periods", "overrun_hold_periods"}
        node.setpoint = 0.05
        node._traj = [(1.0, 0.06, 0.0, 0.0, 0.0)]
        assert node.reference(1.15)[0] == 0.05  # 0.15 s from the sample: beyond the default 0.1 s
        set_ok(node, "setpoint_trajectory_timeout", 0.2)
        assert node.reference(1.15)[0] == 0.06
        checked.add("setpoint_trajectory_timeout")
        diags = []
        node.pub_diag.publish = diags.append
        set_ok(node, "diagnostics_decimation", 4)
        for k in range(12):
            node._cycle(0.07, 4e5, 6e5, (2, k))
        assert len(diags) == 3 and len(sent) == 12
        checked.add("diagnostics_decimation")
        # the pressure sensors' offset and gain: the estimator and the law see (measured - offset)/gain
        set_ok(node, "line_resistance", 0.0)  # (behind hoses, set in the loop above, less the hoses' drop)
        seen = []
        node.estimator.update = lambda x, p1, p2: seen.append((p1, p2)) or EST
        for name, value, want in (("pressure_sensor_offset_p1", -15000.0, (4e5 + 15000.0, 6e5)),
                                  ("pressure_sensor_gain_p2", 0.96, (4e5 + 15000.0, 6e5 / 0.96)),
                                  ("pressure_sensor_offset_p2", 2000.0, (4e5 + 15000.0, (6e5 - 2000.0) / 0.96)),
                                  ("pressure_sensor_gain_p1", 1.05, ((4e5 + 15000.0) / 1.05, (6e5 - 2000.0) / 0.96))):
            set_ok(node, name, value)
            node._cycle(0.07, 4e5, 6e5, (3, len(seen)))
            assert seen[-1] == pytest.approx(want, rel=1e-12), name
            checked.add(name)
        for name in ("pressure_sensor_offset_p1", "pressure_sensor_gain_p1"):
            assert not node.set_parameters([Parameter(name, value=1e9)])[0].successful  # outside +-1e7 Pa / 0.1..10
        # the LVDT nonlinearity: the estimator and the law see the position it is the reading of
        node.estimator.update = lambda x, p1, p2: seen.append(x) or EST
        set_ok(node, "position_sensor_centre", 0.05)
        set_ok(node, "position_sensor_quadratic", -0.6)
        node._cycle(0.09, 4e5, 6e5, (4, 0))
        assert seen[-1] == SensorArtefacts(position_quadratic=-0.6, position_centre=0.05).true_position(0.09)
        checked |= {"position_sensor_centre", "position_sensor_quadratic"}
        # refusals keep the old value: a gain the law refuses, a geometry that cannot be, an int for an int
        for name, bad, why in (("lambda1", 0.0, "lambda1"), ("lambda1", -1.0, "lambda1"), ("eps", 0.0, "eps"), ("rod_diameter", 0.05, "bore"),
                               ("observer_bandwidth", 5000.0, "observer_bandwidth"), ("switching_law", "foo", "unknown")):
            old = node.get_parameter(name).value
            r = node.set_parameters([Parameter(name, value=bad)])[0]
            assert not r.successful and why in r.reason, (name, r.reason)
            assert node.get_parameter(name).value == old
        # the open bound is what the descriptor says (ros2 param describe): the smallest double above 0, "> 0"
        desc = node.describe_parameter("lambda1")
        assert desc.floating_point_range[0].from_value == math.nextafter(0.0, 1.0) and "> 0" in desc.additional_constraints
        old_lambda1 = v["lambda1"]
        set_ok(node, "lambda1", 1e-300)  # above the open bound: accepted
        set_ok(node, "lambda1", old_lambda1)
        r = node.set_parameters([Parameter("eps", value=3)])[0]  # `ros2 param set ... eps 3`
        assert r.successful and node.gains.eps == 3.0 and node.get_parameter("eps").type_ == Parameter.Type.DOUBLE
        assert not node.set_parameters([Parameter("control_rate", value=500.0)])[0].successful  # read-only
    finally:
        node.destroy_node()
    assert checked == set(sc_mod.PARAMS.names(writable=True))


# --- friction_estimator ---------------------------------------------------------------------------
def test_friction_estimator_every_writable_parameter_takes_effect(ctx):
    node = fe_mod.FrictionEstimatorNode(context=ctx)
    checked = set()
    try:
        xs = 0.07 + 1e-3 * np.sin(np.arange(200) * 0.05)
        for name, value in (("velocity_estimator", "filtered_derivative"), ("velocity_filter_time_constant", 0.2),
                            ("velocity_estimator", "observer"), ("observer_bandwidth", 60.0)):
            set_ok(node, name, value)
            v = node.params_binding.values
            node.core.reset()
            params = node.params_binding.built["model"]
            ref = FrictionEstimatorCore(params, node.dt, v["velocity_estimator"], v["observer_bandwidth"],
                                        v["velocity_filter_time_constant"])
            assert [node.core.update(x, 4e5, 6e5).velocity for x in xs] == [ref.update(x, 4e5, 6e5).velocity for x in xs]
            checked.add(name)
        for name in PARAMETER_NAMES:
            clear_overlap(node, name)
            params = node.params_binding.built["model"]
            new = params.replace(**{name: plant_model_value(name, params)})
            set_ok(node, name, new[name])
            assert np.array_equal(node.core.P, new.to_array()), name
            checked.add(name)
        node.core.reset()
        f_before = [node.core.update(x, 4e5, 6e5).friction for x in xs]
        set_ok(node, "mass", node.params_binding.built["model"]["mass"] * 2)
        node.core.reset()
        assert [node.core.update(x, 4e5, 6e5).friction for x in xs] != f_before  # F = drive - m a
    finally:
        node.destroy_node()
    assert checked == set(fe_mod.PARAMS.names(writable=True))


# --- plant_sim ------------------------------------------------------------------------------------
def lockstep_node(ctx, **params):
    overrides = [Parameter("clock_mode", value="lockstep"), Parameter("lockstep_wait_for_estimate", value=False)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    node = ps_mod.PlantSim(context=ctx, parameter_overrides=overrides)
    node.published = []
    real = node.sensors.publish
    node.sensors.publish = lambda *a: (node.published.append(a), real(*a))
    node.clocks = []
    real_clock = node.pub_clock.publish
    node.pub_clock.publish = lambda m: (node.clocks.append(m), real_clock(m))
    return node


def answer(node, u, n):
    for _ in range(n):
        node._on_command(Float64(data=u))


def test_plant_sim_every_writable_parameter_takes_effect(ctx, tmp_path):
    checked = set()
    node = lockstep_node(ctx)
    try:
        # the true plant: every constant rebuilds the simulator; the state carries on
        for name in PARAMETER_NAMES:
            clear_overlap(node, name)
            new = node.params.replace(**{name: plant_model_value(name, node.params)})
            if name == "valve_delay":
                continue  # below, with its own behaviour
            set_ok(node, name, new[name])
            assert np.array_equal(node.sim.P, new.to_array()), name
            checked.add(name)
        assert node.sim.state.shape == (11,)  # hoses and a compliant load: the structural layout
        assert node._measure()[1:3] == (node.sim.state[7], node.sim.state[8])  # the sensors at the valve ports
        # back to the 7-state layout (the structural one takes several substeps a step, carried from step to
        # step: a fresh simulator, as the twins below, starts at the full step, as the 7-state plant runs)
        set_ok(node, "line_resistance", 0.0)
        set_ok(node, "load_mass", 0.0)
        # ... and the next steps are those of a fresh simulator with the new plant from the same state
        set_ok(node, "supply_pressure", 1.0e6)
        twin = PlantSimulator(node.params, state=node.sim.state.copy(), n_sub=node.sim.n_sub, t0=node.sim.t)
        answer(node, 2.0, 20)
        for _ in range(20):
            twin.step(2.0, 1e-3)
        np.testing.assert_array_equal(node.sim.state, twin.state)
        # valve_delay: a new transport delay applies at once (the old code only updated a copy)
        answer(node, 0.0, 50)
        set_ok(node, "valve_delay", 0.005)
        x_v0 = node.sim.state[XV]
        answer(node, 5.0, 4)
        assert abs(node.sim.state[XV] - x_v0) < 1e-9  # 4 ms after the command: the valve has not moved
        answer(node, 5.0, 6)
        assert node.sim.state[XV] > x_v0 + 0.1
        checked.add("valve_delay")
        # n_sub: integrator substeps (a fresh simulator with that n_sub gives the same steps)
        set_ok(node, "n_sub", 5)
        twin = PlantSimulator(node.params, state=node.sim.state.copy(), n_sub=5, t0=node.sim.t)
        twin._u_hist, twin._delay = list(node.sim._u_hist), node.sim._delay
        answer(node, 1.0, 5)
        for _ in range(5):
            twin.step(1.0, 1e-3)
        np.testing.assert_array_equal(node.sim.state, twin.state)
        checked.add("n_sub")
        # sensor noise and its seed
        set_ok(node, "sensor_noise", True)
        set_ok(node, "noise_seed", 42)
        rng = np.random.default_rng(42)
        y = node.sim.state
        meas = node._measure()
        r = rng.standard_normal(4)
        from hydraulic_ros.sim.closed_loop import TYPICAL_NOISE
        assert meas[0] == y[2] + TYPICAL_NOISE["x_p"] * r[0]
        checked |= {"sensor_noise", "noise_seed"}
        set_ok(node, "sensor_noise", False)
        # the true sensor chain: measured p = gain p + offset; the LVDT through 1/(tau s + 1)^order
        for name, value in (("pressure_sensor_offset_p1", -15000.0), ("pressure_sensor_gain_p1", 0.96),
                            ("pressure_sensor_offset_p2", 2000.0), ("pressure_sensor_gain_p2", 1.02)):
            set_ok(node, name, value)
            checked.add(name)
        p1, p2 = node.sim.sensor_pressures()
        meas = node._measure()
        assert meas[1] == pytest.approx(0.96 * p1 - 15000.0, rel=1e-12)
        assert meas[2] == pytest.approx(1.02 * p2 + 2000.0, rel=1e-12)
        for order in (1, 2):
            set_ok(node, "position_sensor_lag_order", order)
            set_ok(node, "position_sensor_lag", 0.004)
            true, meas = [], []
            for _ in range(30):  # each answer publishes the next sample: record its true and measured x_p
                answer(node, 6.0, 1)
                true.append(node.sim.state[2])
                meas.append(node.published[-1][2])
            a = math.exp(-1e-3 / 0.004)
            stages = [true[0]] * order  # settled at the first sample after the change
            want = [true[0]]
            for x in true[1:]:
                for i in range(order):
                    stages[i] = x = a * stages[i] + (1 - a) * x
                want.append(x)
            assert meas == pytest.approx(want, abs=1e-12), order
            assert abs(meas[-1] - true[-1]) > 1e-6  # the piston moved: the LVDT trails it
            checked |= {"position_sensor_lag", "position_sensor_lag_order"}
        for name, neutral in (("position_sensor_lag", 0.0), ("pressure_sensor_offset_p1", 0.0), ("pressure_sensor_gain_p1", 1.0),
                              ("pressure_sensor_offset_p2", 0.0), ("pressure_sensor_gain_p2", 1.0)):
            set_ok(node, name, neutral)
        # the LVDT nonlinearity: x + q (x - centre)^2
        set_ok(node, "position_sensor_centre", 0.05)
        set_ok(node, "position_sensor_quadratic", -0.6)
        y = node.sim.state
        assert node._measure()[0] == y[2] - 0.6 * (y[2] - 0.05) ** 2
        checked |= {"position_sensor_centre", "position_sensor_quadratic"}
        set_ok(node, "position_sensor_quadratic", 0.0)
        assert node._measure()[1] == node.sim.state[4]  # all neutral: the true pressure again
        # supply decimation and /clock period
        set_ok(node, "supply_rate", 250.0)  # every 4th sample
        set_ok(node, "clock_period", 0.002)  # every 2nd sample
        node.published.clear()
        node.clocks.clear()
        answer(node, 0.0, 40)
        assert sum(1 for a in node.published if a[6] is not None) == 10
        assert len(node.clocks) == 20
        checked |= {"supply_rate", "clock_period"}
        # run_until: pauses there
        t_now = node.k * node.dt
        set_ok(node, "run_until", t_now + 0.010)
        answer(node, 0.0, 30)
        assert node.k * node.dt == pytest.approx(t_now + 0.010)
        set_ok(node, "run_until", -1.0)
        checked.add("run_until")
        # resend timeout: an unanswered sample is published again after it
        # an injected wall clock that only sleeping advances: the pace and the resend judged without timing
        wall = {"t": 1000.0, "slept": 0.0}

        def sleep(dt):
            wall["t"] += dt
            wall["slept"] += dt
        node._wall, node._wall_sleep = (lambda: wall["t"]), sleep
        answer(node, 0.0, 1)  # a sample published at the injected time
        set_ok(node, "lockstep_resend_timeout", 0.05)
        n = len(node.published)
        wall["t"] += 0.04
        node._lockstep_tick()
        assert len(node.published) == n  # 40 ms: not yet
        wall["t"] += 0.02
        node._lockstep_tick()
        assert len(node.published) == n + 1 and node.published[-1][:2] == node.published[-2][:2]  # 60 ms: re-sent
        assert node.resends == 1
        checked.add("lockstep_resend_timeout")
        # the pace: at most lockstep_max_speed simulated s per wall s
        set_ok(node, "lockstep_max_speed", 0.5)
        answer(node, 0.0, 61)  # the first sample starts the pace; 60 more take 60 ms / 0.5 = 0.12 s
        assert wall["slept"] == pytest.approx(0.12, abs=1e-9)
        set_ok(node, "lockstep_max_speed", 0.0)
        wall["slept"] = 0.0
        answer(node, 0.0, 61)
        assert wall["slept"] == 0.0  # as fast as the graph answers
        node._wall, node._wall_sleep = time.monotonic, time.sleep
        checked.add("lockstep_max_speed")
        # waiting for the estimate: with it, a command alone no longer advances
        set_ok(node, "lockstep_wait_for_estimate", True)
        k = node.k
        answer(node, 0.0, 3)
        assert node.k == k
        node._on_estimate(node.sensors._js.pack(*node._stamp_key, 0.0, 0.0))  # any stamped message of that stamp
        assert node.k == k + 1
        checked.add("lockstep_wait_for_estimate")
    finally:
        node.destroy_node()
    # realtime: the watchdog timeout and the latency log
    log = tmp_path / "lat.npz"
    node = ps_mod.PlantSim(context=ctx, parameter_overrides=[Parameter("watchdog_timeout", value=5.0)])
    try:
        node._on_command(Float64(data=3.0))
        t_cmd = node._t_cmd  # the watchdog's decision at injected times after that command
        with node._lock:
            assert node._watchdog(t_cmd + 0.3) == 3.0 and not node._watchdog_tripped  # 5 s
            set_ok(node, "watchdog_timeout", 0.1)
            assert node._watchdog(t_cmd + 0.09) == 3.0
            assert node._watchdog(t_cmd + 0.11) == 0.0 and node._watchdog_tripped
        checked.add("watchdog_timeout")
        time.sleep(0.3)  # the sampling thread runs: samples for the latency log below
        set_ok(node, "latency_log", str(log))
        checked.add("latency_log")
    finally:
        node.destroy_node()
    assert log.is_file() and np.load(log)["samples"] > 100
    assert checked == set(ps_mod.PARAMS.names(writable=True))


# --- hardware_bridge --------------------------------------------------------------------------------
class FakeDriver:
    def __init__(self):
        from hydraulic_ros.drivers.transport import DriverStats

        self.stats, self.sent, self.calibration, self.opened = DriverStats(), [], None, 0

    def open(self):
        self.opened += 1

    def close(self):
        pass

    def read_sample(self, timeout):
        time.sleep(timeout)

    def write_command(self, volts, neutral=False, estop=False):
        self.sent.append((time.monotonic(), volts, neutral, estop))
        return volts


def test_hardware_bridge_every_writable_parameter_takes_effect(ctx):
    from hydraulic_ros.drivers.calibration import Calibration
    from hydraulic_ros.drivers.safety import BridgeSafety, SafetyConfig
    from rosutil import free_udp_ports

    checked = set()
    # transport (read at configure): a real UDP driver binds the port set while unconfigured
    node = hb_mod.HardwareBridge(context=ctx)
    try:
        dev, loc = free_udp_ports(2)
        for name, value in (("device_host", "localhost"), ("device_port", dev), ("local_host", "127.0.0.1"),
                            ("local_port", loc), ("publish_supply", False), ("auth_key_file", rosutil.ROS_ENV[
                                "HYDRAULIC_ROS_DAQ_KEY"])):
            set_ok(node, name, value)
            checked.add(name)
        assert node.trigger_configure().name == "SUCCESS"
        assert node.driver.local_port == loc and node.driver.device_port == dev
        assert node.driver._device_addr == ("127.0.0.1", dev)  # localhost resolved
        assert node.sensors.pub_ps is None
        assert node.driver.auth is not None and node.driver.auth.tag(b"x") == Authenticator(rosutil.DAQ_KEY).tag(b"x")
    finally:
        node.destroy_node()
    node = hb_mod.HardwareBridge(context=ctx)  # allow_unauthenticated: protocol version 1, no key read
    try:
        dev, loc = free_udp_ports(2)
        for name, value in (("device_port", dev), ("local_port", loc), ("auth_key_file", "/nonexistent.key"),
                            ("allow_unauthenticated", True)):
            set_ok(node, name, value)
        assert node.trigger_configure().name == "SUCCESS" and node.driver.auth is None
        checked.add("allow_unauthenticated")
    finally:
        node.destroy_node()
    drv = FakeDriver()
    node = hb_mod.HardwareBridge(driver=drv, context=ctx)
    try:
        assert node.trigger_configure().name == "SUCCESS"
        # safety: the bridge's output is what BridgeSafety gives with the new configuration
        v = node.params_binding.values
        for name in ("watchdog_timeout", "sensor_timeout", "soft_limit_min", "soft_limit_max", "ramp_in_time"):
            e = hb_mod.PARAMS[name]
            value = {"soft_limit_min": 0.01, "soft_limit_max": 0.12}.get(name, new_value(e, v[name]))
            set_ok(node, name, value)
            assert getattr(node.safety.config, name) == value
            checked.add(name)
        want = BridgeSafety(SafetyConfig(**{k: v[k] for k in hb_mod.SAFETY_NAMES}), active=True)
        now = time.monotonic()
        assert node.trigger_activate().name == "SUCCESS"
        for s in (node.safety, want):
            s._t_active = now  # the same ramp start
            s.sensor(0.125, now)  # above the new soft_limit_max 0.12 (the old 0.1504 would pass)
        assert node.safety.command(2.0, now + 0.01) == want.command(2.0, now + 0.01) == (0.0, "soft_limit_max")
        for s in (node.safety, want):
            s.sensor(0.06, now + 0.02)
        assert node.safety.command(-4.0, now + 0.02) == want.command(-4.0, now + 0.02)
        # reset_reactivates: the reset re-activates
        set_ok(node, "reset_reactivates", True)
        node._on_estop(type("B", (), {"data": True})())
        assert node.lifecycle_state() == "inactive"
        node._on_estop_reset(type("B", (), {"data": True})())
        assert node.lifecycle_state() == "active"
        checked.add("reset_reactivates")
        # keep-alive: the current output (0 V, inactive) re-sent at least this often
        assert node.trigger_deactivate().name == "SUCCESS"
        # the keep-alive decision at injected times (the reader thread also sends: judge _send alone)
        node._stop.set()
        node._thread.join()
        for period, want in ((0.25, 5), (0.0625, 17)):  # 1 s of calls every 1/64 s (binary-exact times)
            set_ok(node, "keepalive_period", period)
            drv.sent.clear()
            node._t_sent = -math.inf
            with node._lock:
                for i in range(65):
                    node._send(0.0, "inactive", 2048.0 + i / 64)
            assert len(drv.sent) == want, (period, len(drv.sent))
        checked.add("keepalive_period")
        # calibration: the driver converts with the new calibration at once
        for name in hb_mod.CALIBRATION_NAMES:
            e = hb_mod.PARAMS[name]
            set_ok(node, name, new_value(e, v[name]) if name != "shunt_resistance" else 200.0)
            checked.add(name)
        assert drv.calibration == Calibration.from_values(**{k: v[k] for k in hb_mod.CALIBRATION_NAMES})
        assert drv.calibration.p1.shunt == 200.0 and drv.calibration.piston.gain == v["piston_lvdt_gain"]
    finally:
        node.destroy_node()
    assert checked == set(hb_mod.PARAMS.names(writable=True))


def test_shipped_defaults_are_the_tables_defaults():
    """The config files and the code agree (the defaults in the code are the files' values), and every
    float in them reads as a float (1.0e+4, not 1.0e4: PyYAML and ros2 param load read that as a string)."""
    import os

    import yaml

    from rosutil import ROOT

    tables = {"smc_controller": sc_mod.PARAMS, "friction_estimator": fe_mod.PARAMS, "plant_sim": ps_mod.PARAMS,
              "hardware_bridge": hb_mod.PARAMS}
    for node, table in tables.items():
        doc = yaml.safe_load(open(os.path.join(ROOT, "config", f"{node}.yaml")))
        assert list(doc) == ["/**"], node  # one file per node; the layout ros2 param load takes
        values = doc["/**"]["ros__parameters"]
        defaults = table.defaults(PLANT.to_dict())
        for k, val in values.items():
            e = table[k]
            assert not e.read_only, (node, k)  # ros2 param load would report a read-only one as failed
            assert isinstance(val, e.type) or (e.type is float and isinstance(val, float)), (node, k, val)
            assert val == pytest.approx(defaults[k], rel=1e-12) if e.type is float else val == defaults[k], (node, k)
    plant = yaml.safe_load(open(os.path.join(ROOT, "config", "hydraulic_ros.yaml")))["/**"]["ros__parameters"]
    assert all(isinstance(v, float) for v in plant.values()), {k: v for k, v in plant.items() if not isinstance(v, float)}
    assert PlantParameters.from_dict(plant).to_dict() == PLANT.to_dict()

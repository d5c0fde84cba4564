"""The ROS 2 walkthrough of docs/guide/ros.md, run command by command over real DDS, in both installs'
forms (issue 19 item 4).

Every ```sh block after a ``<!-- ros-walkthrough NAME -->`` line in docs/guide/ros.md runs in one test,
once per form: ``ros2`` (the page's own lines: ``ros2 run hydraulic_ros NAME`` for the package's
executables, the colcon install) and ``pip`` (the plain-pip equivalents the page states once: NAME from
the venv's bin folder, ``hydraulic-launch``/``hydraulic-param``/``hydraulic-lifecycle`` for ``ros2
launch``/``param``/``lifecycle``). Its commands
run in order in a scratch folder (``config/`` linked to the package's), a trailing ``&`` starts a
background process that lives until the block ends. After each command the test checks what the README
says it does (:func:`check`), on the graph itself: piston positions on ``NS/joint_states``, parameter
values through the parameter services, the lifecycle state, and what the valve really gets (the device
emulator's status reply).

In the ``ros2`` form, where the ros2 CLI is not installed (the PyPI world), ``ros2 run hydraulic_ros NAME``
runs NAME's entry point (the module ``main`` that colcon's ``lib/hydraulic_ros/NAME`` calls;
test_colcon_build checks those are installed) and the other ``ros2`` lines run through the package's
equivalents: ``ros2 launch hydraulic_ros hydraulic_graph.launch.py ARGS`` as ``hydraulic-launch ARGS``,
``ros2 param``/``ros2 lifecycle`` as ``hydraulic-param``/``hydraulic-lifecycle`` (same arguments),
``ros2 topic pub --once TOPIC TYPE YAML`` as an rclpy publisher with default QoS (depth 10, reliable,
volatile) that waits for one matched subscription, publishes once and stays 0.1 s (what ``ros2 topic
pub --once`` does), ``ros2 bag record -o OUT ...`` as ``hydraulic-record live OUT --format bag`` (no
rosbag2 on PyPI). ``HYDRAULIC_ROS2_CLI=1`` with ``ros2`` on the PATH (and this package in the ament
index) runs the ros2 lines verbatim instead. The emulator's UDP ports are replaced by free ones so a
parallel run cannot collide (the bridge gets them through an extra ``params_file:=``).
"""
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time

import pytest
import yaml

from rosutil import ROOT, RosHarness, free_udp_ports, ros_env
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from hydraulic_ros.cli.processes import ChildProcess, module_command, stop_all
from hydraulic_ros.drivers import protocol as proto
from hydraulic_ros.drivers.emulator import query_status
from hydraulic_ros.nodes.qos import SENSOR_QOS


REAL_ROS2 = os.environ.get("HYDRAULIC_ROS2_CLI") == "1" and shutil.which("ros2") is not None
TOOLS = {"setpoint": "hydraulic_ros.nodes.setpoint", "device_emulator": "hydraulic_ros.drivers.emulator",
         "hydraulic-diagnose": "hydraulic_ros.cli.diagnose", "hydraulic-launch": "hydraulic_ros.cli.launch",
         "hydraulic-param": "hydraulic_ros.cli.param", "hydraulic-lifecycle": "hydraulic_ros.cli.lifecycle",
         "hydraulic-record": "hydraulic_ros.cli.record"}
TOL = 5e-4  # m, "the piston reaches the setpoint"


PAGE = os.path.join(ROOT, "docs", "guide", "ros.md")
VENV_BIN = os.path.dirname(sys.executable)  # the plain-pip install's console scripts
FORMS = ("ros2", "pip")
ROS2_TOOL = {"launch": "hydraulic-launch", "param": "hydraulic-param", "lifecycle": "hydraulic-lifecycle"}


def walkthroughs() -> dict:
    text = open(PAGE, encoding="utf-8").read()
    return {m.group(1): [ln.strip() for ln in m.group(2).splitlines() if ln.strip() and not ln.strip().startswith("#")]
            for m in re.finditer(r"<!-- ros-walkthrough (\w+) -->\s*```sh\n(.*?)```", text, re.S)}


def test_page_has_the_walkthroughs_in_the_colcon_form():
    w = walkthroughs()
    assert list(w) == ["sim", "diagnose", "rig"] and len(w["sim"]) >= 12 and len(w["rig"]) >= 9
    # the package's executables through ros2 run (a colcon install has no bare `setpoint` on the PATH)
    lines = [ln for block in w.values() for ln in block]
    for name in ("setpoint", "device_emulator", "hydraulic-diagnose"):
        assert all(ln.startswith("ros2 run hydraulic_ros ") for ln in lines if name in shlex.split(ln)[:4]), name
    # and every one of them is an installed console script of the plain-pip form
    for ln in lines:
        tokens = shlex.split(ln)
        if tokens[:3] == ["ros2", "run", "hydraulic_ros"]:
            assert os.access(os.path.join(VENV_BIN, tokens[3]), os.X_OK), tokens[3]


# --- the graph as the checks see it ---------------------------------------------------------------------
class Observer(RosHarness):
    """Piston positions of every namespace the walkthrough uses (absolute topic names)."""

    def __init__(self, namespaces):
        super().__init__("readme_observer", namespace="/")
        self.x = {}
        self.n = {}
        for ns in namespaces:
            self.x[ns], self.n[ns] = None, 0
            self.node.create_subscription(JointState, f"{ns}/joint_states", lambda m, ns=ns: self._on_js(ns, m), SENSOR_QOS)
        self.commands = self.collect(Float64, "/rig/valve_command", 10)

    def _on_js(self, ns, m):
        self.x[ns] = m.position[list(m.name).index("piston")]
        self.n[ns] += 1

    def wait_for_samples(self, ns, timeout=60.0):
        n0 = self.n[ns]
        return self.spin_until(lambda: self.n[ns] > n0 + 100, timeout)

    def wait_at(self, ns, target, timeout=20.0, hold=0.5):
        """True once the piston of ``ns`` stayed within TOL of ``target`` for ``hold`` s."""
        end = time.monotonic() + timeout
        since = None
        while time.monotonic() < end:
            self.spin_for(0.02)
            x = self.x[ns]
            if x is not None and abs(x - target) < TOL:
                since = since or time.monotonic()
                if time.monotonic() - since >= hold:
                    return True
            else:
                since = None
        return False


# --- running one command ------------------------------------------------------------------------------
class Walk:
    def __init__(self, tmp_path, observer, form="ros2"):
        self.cwd, self.obs, self.form = tmp_path, observer, form
        if not (tmp_path / "config").exists():
            os.symlink(os.path.join(ROOT, "config"), tmp_path / "config")
        self.background: list[ChildProcess] = []
        self.dev, self.loc = free_udp_ports(2)
        self.ports_file = tmp_path / "ports.yaml"
        self.ports_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"device_port": self.dev,
                                                                                 "local_port": self.loc}}}))
        self.log_dir = tmp_path / "logs"
        self.log_dir.mkdir(exist_ok=True)

    def argv(self, tokens):
        """The command to run for README ``tokens`` (see the module docstring), or a callable."""
        tokens = [t.replace("49152", str(self.dev)).replace("49153", str(self.loc)) for t in tokens]
        if tokens[:3] == ["ros2", "run", "hydraulic_ros"]:
            if self.form == "pip":
                return [os.path.join(VENV_BIN, tokens[3]), *tokens[4:]]
            return tokens if REAL_ROS2 else module_command(TOOLS[tokens[3]], tokens[4:])
        if self.form == "pip" and tokens[0] == "ros2" and tokens[1] in ROS2_TOOL:
            args = tokens[4:] if tokens[1] == "launch" else tokens[2:]
            if tokens[1] == "launch" and "plant:=hardware_bridge" in tokens:
                args.append(f"params_file:={self.ports_file}")
            return [os.path.join(VENV_BIN, ROS2_TOOL[tokens[1]]), *args]
        if tokens[:3] == ["ros2", "topic", "pub"] and not REAL_ROS2:
            return lambda: publish_once(tokens)  # rosidl_runtime_py (ros2 topic pub's YAML -> message) is not on PyPI
        if tokens[:3] == ["ros2", "launch", "hydraulic_ros"]:
            extra = [f"params_file:={self.ports_file}"] if "plant:=hardware_bridge" in tokens else []
            if REAL_ROS2:
                return tokens + extra
            return module_command(TOOLS["hydraulic-launch"], [*tokens[4:], *extra])
        if tokens[:3] == ["ros2", "bag", "record"]:  # no rosbag2 on PyPI, even with the ros2 CLI
            out = tokens[tokens.index("-o") + 1]
            ns = namespace_of(tokens)
            return module_command(TOOLS["hydraulic-record"], ["live", out, "--format", "bag",
                                                              "--ros-args", "-r", f"__ns:={ns}"])
        if tokens[0] == "ros2" and not REAL_ROS2:
            return module_command(TOOLS[{"param": "hydraulic-param", "lifecycle": "hydraulic-lifecycle"}[tokens[1]]],
                                  tokens[2:])
        if tokens[0] in TOOLS:
            return module_command(TOOLS[tokens[0]], tokens[1:])
        return tokens

    def run(self, line):
        tokens = shlex.split(line)
        background = tokens[-1] == "&"
        tokens = tokens[:-1] if background else tokens
        cmd = self.argv(tokens)
        if callable(cmd):
            return cmd()
        name = f"{len(self.background)}_" + re.sub(r"\W+", "_", " ".join(tokens[:3]))[:40]
        p = ChildProcess(cmd, ros_env(), str(self.log_dir / f"{name}_{time.monotonic_ns()}.log"), name, True,
                         cwd=str(self.cwd))
        if background:
            self.background.append(p)
            return p
        end = time.monotonic() + 120.0
        while p.proc.poll() is None and time.monotonic() < end:
            self.obs.spin_for(0.05)  # keep the observer's view current while the command runs
        if p.proc.poll() is None:
            p.stop(signal.SIGKILL)
        return subprocess.CompletedProcess(cmd, p.proc.returncode, p.output(), "")

    def close(self) -> dict:
        """Ctrl-C to every background process, the last started first (a recorder writes its bag then:
        it gets 60 s)."""
        return stop_all(list(reversed(self.background)), timeout=60.0)


def publish_once(tokens):
    """``ros2 topic pub --once TOPIC TYPE YAML`` with a default-QoS rclpy publisher (waits for one matched
    subscription, publishes, stays 0.1 s, as ros2 topic pub does)."""
    import importlib

    args = [t for t in tokens[3:] if t != "--once"]
    topic, type_name, values = args[0], args[1], yaml.safe_load(args[2])
    pkg, _, name = type_name.split("/")
    msg_type = getattr(importlib.import_module(f"{pkg}.msg"), name)
    with RosHarness("ros2_topic_pub", namespace="/") as h:
        pub = h.node.create_publisher(msg_type, topic, 10)
        assert h.wait_for_subscribers(pub, timeout=20.0), f"no subscriber on {topic}"
        pub.publish(msg_type(**values))
        h.spin_for(0.1)
    return subprocess.CompletedProcess(tokens, 0, "", "")


# --- what each command does ---------------------------------------------------------------------------
def namespace_of(tokens):
    for t in tokens:
        if t.startswith("__ns:="):
            return t[6:]
        if t.startswith("namespace:="):
            return "/" + t[11:]
    topic = next((t for t in tokens if t.startswith("/")), None)
    return "/" + topic.strip("/").split("/")[0] if topic else "/hydraulic"


def check(walk, line, result, state):
    """The README's claim for ``line`` (after it ran)."""
    obs = walk.obs
    tokens = [t for t in shlex.split(line) if t != "&"]
    if tokens[:3] == ["ros2", "run", "hydraulic_ros"]:
        tokens = tokens[3:]  # the checks judge what the executable does, whichever form ran it
    ns = namespace_of(tokens)
    if isinstance(result, ChildProcess):  # background: it came up
        time.sleep(0.2)
        assert result.returncode is None, result.output()[-2000:]
        if "launch" in tokens and "plant:=hardware_bridge" not in tokens:
            assert obs.wait_for_samples(ns), f"no {ns}/joint_states: {result.output()[-2000:]}"
            state.setdefault("graphs", []).append(ns)
        elif "launch" in tokens:
            assert obs.spin_until(lambda: "/rig/hardware_bridge" in
                                  {f"{n_ns.rstrip('/')}/{n}" for n, n_ns in obs.node.get_node_names_and_namespaces()}, 60)
        elif tokens[0] == "device_emulator":
            assert result.wait_for_output("sending to", 30), result.output()
        elif tokens[:3] == ["ros2", "bag", "record"]:
            assert result.wait_for_output("recording", 30), result.output()
            obs.spin_for(1.0)  # subscribed and matched
        return
    assert result.returncode == 0, (line, result.stdout[-3000:])
    if tokens[:2] == ["device_emulator", "--make-key"]:
        key = os.environ["HYDRAULIC_ROS_DAQ_KEY"]  # the test run's own key (rosutil): created or kept, mode 0600
        assert os.stat(key).st_mode & 0o777 == 0o600 and "key" in result.stdout, result.stdout
        return
    if tokens[:2] == ["ros2", "topic"] and tokens[3].endswith("/setpoint"):
        target = yaml.safe_load(tokens[-1])["data"]
        _moves_only(obs, state, ns, target)
    elif tokens[:2] == ["setpoint", "step"]:
        _moves_only(obs, state, ns, float(tokens[tokens.index("--target") + 1]))
    elif tokens[:3] == ["ros2", "param", "set"]:
        node, name, value = tokens[3:6]
        from hydraulic_ros.cli.param import get_parameters, parse_value

        want = parse_value(value)
        got = get_parameters(obs.node, node, [name], executor=obs.executor)[name]
        assert got == (float(want) if isinstance(want, int) and not isinstance(want, bool) else want), (name, got)
    elif tokens[:3] == ["ros2", "param", "load"]:
        keys = yaml.safe_load(open(walk.cwd / tokens[4]))["/**"]["ros__parameters"]
        lines = [ln for ln in result.stdout.splitlines() if ln.startswith("Set parameter")]
        assert len(lines) == len(keys) and all("successful" in ln for ln in lines), result.stdout
    elif tokens[0] == "hydraulic-diagnose":
        import json

        assert "storage_identifier: mcap" in (walk.cwd / tokens[1] / "metadata.yaml").read_text()  # as ros2 bag writes
        rep = json.load(open(walk.cwd / tokens[tokens.index("--out") + 1] / "report.json"))
        # nothing is hidden in that plant: the verdict is none; the lockstep recording is gap-free at 1 ms
        assert rep["verdict"]["effect"] == "none", rep["verdict"]
        smp = rep["recording"]["sampling"]
        assert smp["dt_s"] == pytest.approx(1e-3, rel=1e-9) and smp["lost_samples"] == 0, smp
        state["diagnosis"] = rep["verdict"]
    elif tokens[:3] == ["ros2", "lifecycle", "set"]:
        _lifecycle_check(walk, tokens[4], state)
    elif tokens[:3] == ["ros2", "lifecycle", "get"]:
        assert result.stdout.strip().splitlines()[-1] == "inactive [2]", result.stdout
    elif tokens[:2] == ["ros2", "topic"] and tokens[3].endswith("/estop"):
        assert obs.spin_until(lambda: _valve(walk)["u_applied"] == 0.0 and _valve(walk)["flags"] & proto.CMD_FLAG_ESTOP, 5)
        assert _state(obs, "/rig/hardware_bridge") == "inactive"
    elif tokens[:2] == ["ros2", "topic"] and tokens[3].endswith("/estop_reset"):
        n0 = len(obs.commands)
        assert obs.spin_until(lambda: not _valve(walk)["flags"] & proto.CMD_FLAG_ESTOP, 5)  # latch cleared
        obs.spin_for(0.5)
        assert len(obs.commands) > n0 + 100  # the controller commanded all along
        assert _valve(walk)["u_applied"] == 0.0 and _state(obs, "/rig/hardware_bridge") == "inactive"


def _moves_only(obs, state, ns, target):
    """``ns``'s piston goes to ``target``; the pistons of the other graphs stay where they were."""
    others = {o: obs.x[o] for o in state.get("graphs", []) if o != ns and obs.x[o] is not None}
    assert obs.wait_at(ns, target), f"{ns} piston at {obs.x[ns]}, not {target}"
    for o, x0 in others.items():
        assert abs(obs.x[o] - x0) < 2e-4, f"{o} moved from {x0} to {obs.x[o]} when {ns} was stepped"


def _valve(walk):
    return query_status("127.0.0.1", walk.dev)


def _state(obs, node):
    from hydraulic_ros.cli.lifecycle import get_state

    return get_state(obs.node, node, executor=obs.executor)[0]


def _lifecycle_check(walk, transition, state):
    obs = walk.obs
    if transition == "configure":  # transport open: sensors publish, the valve held at 0 V
        assert obs.wait_for_samples("/rig", 30)
        obs.spin_for(0.3)
        st = _valve(walk)
        assert st["u_applied"] == 0.0 and st["flags"] & proto.CMD_FLAG_NEUTRAL and st["commands"] > 0
        assert _state(obs, "/rig/hardware_bridge") == "inactive"
    elif transition == "activate":  # commands pass (the controller's, as it holds the piston)
        assert _state(obs, "/rig/hardware_bridge") == "active"
        assert obs.spin_until(lambda: not _valve(walk)["flags"] & proto.CMD_FLAG_NEUTRAL, 5), _valve(walk)
        state["activations"] = state.get("activations", 0) + 1


def run_blocks(names, tmp_path, form="ros2"):
    """Run the README blocks ``names`` in one scratch folder; each block's background processes are
    stopped (SIGINT, as Ctrl-C) at its end and must exit 0 without a traceback."""
    state = {}
    for name in names:
        lines = walkthroughs()[name]
        namespaces = sorted({namespace_of(shlex.split(ln)) for ln in lines} | {"/hydraulic"})
        with Observer(namespaces) as obs:
            walk = Walk(tmp_path, obs, form)
            try:
                for line in lines:
                    t0 = time.monotonic()
                    check(walk, line, walk.run(line), state)
                    state.setdefault("seconds", []).append((line[:50], round(time.monotonic() - t0, 1)))
            except BaseException:
                for p in walk.background:
                    print(f"--- {p.name}\n{p.output()[-3000:]}")
                raise
            finally:
                codes = walk.close()
            for p in walk.background:
                out = p.output()
                assert "Traceback" not in out and "Exception in" not in out, (p.name, out[-3000:])
            assert all(c == 0 for c in codes.values()), codes
    print(state)
    return state


@pytest.mark.flaky(reruns=1, reruns_delay=1, reason="real-time graph over DDS on a shared 2-core machine: on a starved host samples arrive late (the controller then holds 0 V) or a reply window passes")
@pytest.mark.parametrize("form", FORMS)
def test_walkthrough_sim_namespaces_bag_and_diagnosis(tmp_path, form):
    state = run_blocks(["sim", "diagnose"], tmp_path, form)
    assert state["graphs"] == ["/hydraulic", "/cyl2"] and state["diagnosis"]["effect"] == "none"


# serial: the device emulator, the bridge and the controller run in real time at 1 kHz; beside the
# CPU-heavy diagnoses of the other xdist worker, samples arrived late (controller holding 0 V, 1163 stale
# warnings, the piston 1 mm off its setpoint: CI of 2026-12-21), so it runs in make test's serial part
@pytest.mark.serial
@pytest.mark.flaky(reruns=1, reruns_delay=1, reason="real-time graph over DDS on a shared 2-core machine: on a starved host samples arrive late (the controller then holds 0 V) or a reply window passes")
@pytest.mark.parametrize("form", FORMS)
def test_walkthrough_rig_lifecycle_and_estop(tmp_path, form):
    state = run_blocks(["rig"], tmp_path, form)
    assert state["activations"] == 2

"""hydraulic-launch: the graph of ``launch/hydraulic_graph.launch.py`` without ``ros2 launch``
(plain-pip installs); same launch arguments, ``name:=value``:

    hydraulic-launch                                  # = ros2 launch hydraulic_ros hydraulic_graph.launch.py
    hydraulic-launch namespace:=cyl2                  # a second cylinder: /cyl2/plant_sim, /cyl2/joint_states ...
    hydraulic-launch lockstep:=true                   # plant_sim in lockstep, the others on /clock
    hydraulic-launch params_file:=my_gains.yaml       # loaded after the package's files (overrides them)
    hydraulic-launch plant:=hardware_bridge           # the rig (lifecycle: configure and activate it) instead

Arguments: ``namespace`` (default ``hydraulic``), ``lockstep`` (false),
``params_file`` (none), ``plant`` (``plant_sim`` | ``hardware_bridge``).
Every node gets ``config/hydraulic_ros.yaml`` (plant model) and its own
``config/NODE.yaml``, then ``params_file``. ``--log-dir DIR`` writes each
node's output to ``DIR/NODE.log`` (default: this terminal).

Ctrl-C (SIGINT) or SIGTERM stops every child in the reverse order of their
start (the controller first: it publishes 0 V before it exits, so the last
valve command of every stop is 0 V; then the plant or bridge, which sends 0 V
to the valve too), each by SIGINT, then SIGKILL after 5 s, and exits 0; if a node dies the others are stopped and the exit code is 1; a
node outlives no SIGKILL of this process (``processes.die_with_parent``). Bad
arguments: one line, exit 2.
"""
from __future__ import annotations

import os
import signal
import sys
import time

from .common import OneLineParser

ERR = 2
LAUNCH_ARGUMENTS = {"namespace": "hydraulic", "lockstep": "false", "params_file": "", "plant": "plant_sim"}
PLANTS = ("plant_sim", "hardware_bridge")


def package_config(name: str) -> str | None:
    """``config/NAME`` of the source tree, or of ``share/hydraulic_ros`` in a ROS install.

    Parameters
    ----------
    name : str
        File name in ``config/``.

    Returns
    -------
    str or None
        Its path, or None.
    """
    from .processes import ROOT

    cands = [os.path.join(ROOT, "config", name)]
    try:
        from ament_index_python.packages import get_package_share_directory  # type: ignore

        cands.append(os.path.join(get_package_share_directory("hydraulic_ros"), "config", name))
    except Exception:  # noqa: BLE001 - no ament index
        pass
    return next((os.path.normpath(c) for c in cands if os.path.isfile(c)), None)


def parse_launch_arguments(items) -> dict:
    """``["namespace:=cyl2", ...]`` -> the argument dict (defaults filled); raises ValueError (one line).

    Parameters
    ----------
    items : iterable of str
        ``name:=value`` items.

    Returns
    -------
    dict
        Argument name -> value.
    """
    out = dict(LAUNCH_ARGUMENTS)
    for it in items:
        name, sep, value = it.partition(":=")
        if not sep:
            raise ValueError(f"launch argument {it!r} is not name:=value")
        if name not in out:
            raise ValueError(f"unknown launch argument '{name}'; known: {', '.join(LAUNCH_ARGUMENTS)}")
        out[name] = value
    if out["lockstep"].lower() not in ("true", "false"):
        raise ValueError(f"lockstep:={out['lockstep']}: expected true or false")
    if out["plant"] not in PLANTS:
        raise ValueError(f"plant:={out['plant']}: expected one of {', '.join(PLANTS)}")
    if out["plant"] == "hardware_bridge" and out["lockstep"].lower() == "true":
        raise ValueError("lockstep:=true needs plant:=plant_sim (the rig runs in real time)")
    if out["params_file"] and not os.path.isfile(out["params_file"]):
        raise ValueError(f"parameter file {out['params_file']} does not exist")
    if not out["namespace"].strip("/"):
        raise ValueError("namespace:= must not be empty")
    return out


def graph_nodes(a: dict) -> list[tuple[str, list[str], dict]]:
    """[(executable, parameter files, parameters)] of the graph for launch arguments ``a`` (the one
    definition of the graph: ``launch/hydraulic_graph.launch.py`` builds its Node actions from it).

    Parameters
    ----------
    a : dict
        Launch arguments (:func:`parse_launch_arguments`).

    Returns
    -------
    list of tuple
        (executable, parameter files, parameters) per node.
    """
    lockstep = str(a["lockstep"]).lower() == "true"
    sim = {"use_sim_time": True} if lockstep else {}
    out = []
    plant = {"clock_mode": "lockstep"} if lockstep else {}  # plant_sim publishes /clock itself
    for exe, own in ((a["plant"], plant), ("friction_estimator", sim), ("smc_controller", sim)):
        files = [f for f in ((package_config("hydraulic_ros.yaml") if exe != "hardware_bridge" else None),
                             package_config(f"{exe}.yaml"), a["params_file"] or None) if f]
        out.append((exe, files, own))
    return out


def main(args=None) -> int:
    """Entry point of ``hydraulic-launch``: start the node graph like ``hydraulic_graph.launch.py``."""
    ap = OneLineParser(prog="hydraulic-launch", description="start plant_sim (or hardware_bridge), friction_estimator "
                       "and smc_controller, as ros2 launch hydraulic_ros hydraulic_graph.launch.py does")
    ap.add_argument("arguments", nargs="*", metavar="name:=value",
                    help=f"launch arguments: {', '.join(f'{k} (default {v!r})' for k, v in LAUNCH_ARGUMENTS.items())}")
    ap.add_argument("--log-dir", default=None, help="write each node's output to a file here (default: this terminal)")
    try:
        o = ap.parse_args(args)
        a = parse_launch_arguments(o.arguments)
    except SystemExit as exc:
        return int(exc.code or 0)
    except ValueError as exc:
        print(f"hydraulic-launch: error: {exc}", file=sys.stderr)
        return ERR
    from .processes import first_exit, start_module, stop_all

    stop = {"sig": None}

    def on_signal(sig, _frame):
        stop["sig"] = sig

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    procs = []
    code = 0
    try:
        for name, files, params in graph_nodes(a):
            procs.append(start_module(f"hydraulic_ros.nodes.{name}", params=params, params_files=files, namespace=a["namespace"], name=name,
                                      log_file=os.path.join(o.log_dir, f"{name}.log") if o.log_dir else None,
                                      log_to_terminal=o.log_dir is None, die_with_parent_=True))
        ns = "/" + a["namespace"].strip("/")
        print(f"hydraulic-launch: started {', '.join(f'{ns}/{p.name} (pid {p.pid})' for p in procs)}; Ctrl-C stops all",
              file=sys.stderr)
        while stop["sig"] is None:
            dead = first_exit(procs)
            if dead:
                print(f"hydraulic-launch: {dead[0]} exited with {dead[1]}: stopping the others", file=sys.stderr)
                code = 1
                break
            time.sleep(0.1)
    finally:
        stop_all(list(reversed(procs)))  # the controller first: its 0 V is the last command
        for s, h in old.items():
            signal.signal(s, h)
    return code


if __name__ == "__main__":
    sys.exit(main())

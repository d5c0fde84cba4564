"""hydraulic-lifecycle: get and change the state of a lifecycle node (the hardware bridge) through its
lifecycle services (what ``ros2 lifecycle`` does, for installs without the ros2 CLI; same arguments).

    hydraulic-lifecycle nodes
    hydraulic-lifecycle get /hydraulic/hardware_bridge            # unconfigured [1]
    hydraulic-lifecycle list /hydraulic/hardware_bridge           # the transitions available now
    hydraulic-lifecycle set /hydraulic/hardware_bridge configure  # Transitioning successful

A bare node name is looked up in the graph (as in ``hydraulic-param``).
TRANSITION is a label (configure, activate, deactivate, cleanup, shutdown).
Exit codes: 0 done; 1 the node refused the transition (its log says why);
2 bad input, unknown node or transition, or no answer.
"""
from __future__ import annotations

import sys
import time

from .common import CliError, OneLineParser
from .param import call_service, resolve_node_name, with_client_node

ERR = 2


def get_state(node, target: str, timeout: float = 5.0, executor=None) -> tuple[str, int]:
    """(label, id) of ``target``'s current lifecycle state.

    Parameters
    ----------
    node : rclpy.node.Node
        Local node making the call.
    target : str
        Full name of the node asked.
    timeout : float, optional
        Longest wait [s].
    executor : rclpy.executors.Executor, optional
        Executor to spin while waiting.

    Returns
    -------
    tuple
        (label, id).
    """
    from lifecycle_msgs.srv import GetState

    res = call_service(node, target, GetState, "get_state", GetState.Request(), timeout, executor)
    return res.current_state.label, res.current_state.id


def available_transitions(node, target: str, timeout: float = 5.0, executor=None) -> list[tuple[str, str]]:
    """[(transition label, goal state label)] available from the current state.

    Parameters
    ----------
    node : rclpy.node.Node
        Local node making the call.
    target : str
        Full name of the node asked.
    timeout : float, optional
        Longest wait [s].
    executor : rclpy.executors.Executor, optional
        Executor to spin while waiting.

    Returns
    -------
    list of tuple of str
        (transition, goal state).
    """
    from lifecycle_msgs.srv import GetAvailableTransitions

    res = call_service(node, target, GetAvailableTransitions, "get_available_transitions", GetAvailableTransitions.Request(),
                timeout, executor)
    return [(t.transition.label, t.goal_state.label) for t in res.available_transitions]


def change_state(node, target: str, transition: str, timeout: float = 5.0, executor=None) -> bool:
    """Request ``transition`` (a label) of ``target``; True if it succeeded. Raises CliError for a
    transition that does not exist from the current state.

    Parameters
    ----------
    node : rclpy.node.Node
        Local node making the call.
    target : str
        Full name of the node.
    transition : str
        Transition label, e.g. ``"activate"``.
    timeout : float, optional
        Longest wait [s].
    executor : rclpy.executors.Executor, optional
        Executor to spin while waiting.

    Returns
    -------
    bool
        Whether it succeeded.
    """
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    labels = [t for t, _ in available_transitions(node, target, timeout, executor)]
    if transition not in labels:
        state = get_state(node, target, timeout, executor)[0]
        raise CliError(f"transition '{transition}' not available in state {state} of {target}; available: "
                       f"{', '.join(labels) or 'none'}")
    req = ChangeState.Request(transition=Transition(label=transition))
    return bool(call_service(node, target, ChangeState, "change_state", req, timeout, executor).success)


def lifecycle_nodes(node, wait: float = 1.0) -> list[str]:
    """Full names of the nodes in the graph that offer lifecycle services.

    Parameters
    ----------
    node : rclpy.node.Node
        Local node looking.
    wait : float, optional
        Discovery time [s].

    Returns
    -------
    list of str
        The names.
    """
    time.sleep(wait)  # discovery
    out = []
    for name, ns in node.get_node_names_and_namespaces():
        full = f"{ns.rstrip('/')}/{name}"
        try:
            services = node.get_service_names_and_types_by_node(name, ns)
        except Exception:  # noqa: BLE001 - node left meanwhile
            continue
        if any(s == f"{full}/get_state" for s, _ in services):
            out.append(full)
    return sorted(out)


def main(args=None) -> int:
    """Entry point of ``hydraulic-lifecycle``: get and change lifecycle states (as ``ros2 lifecycle``)."""
    ap = OneLineParser(prog="hydraulic-lifecycle", description="get and change lifecycle states (as ros2 lifecycle)")
    ap.add_argument("--timeout", type=float, default=5.0)
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("nodes")
    g = sub.add_parser("get")
    g.add_argument("node")
    l_ = sub.add_parser("list")
    l_.add_argument("node")
    s = sub.add_parser("set")
    s.add_argument("node"), s.add_argument("transition")
    for p in (g, l_, s):
        p.error = ap.error  # type: ignore[method-assign]
    try:
        opts = ap.parse_args(args)
    except SystemExit as exc:
        return int(exc.code or 0)
    return with_client_node("hydraulic-lifecycle", lambda node: _main(node, opts))


def _main(node, opts) -> int:
    if opts.cmd == "nodes":
        for n in lifecycle_nodes(node):
            print(n)
        return 0
    target = resolve_node_name(node, opts.node)
    if opts.cmd == "get":
        label, sid = get_state(node, target, opts.timeout)
        print(f"{label} [{sid}]")
        return 0
    if opts.cmd == "list":
        for t, goal in available_transitions(node, target, opts.timeout):
            print(f"- {t} -> {goal}")
        return 0
    if change_state(node, target, opts.transition, opts.timeout):
        print("Transitioning successful")
        return 0
    print(f"Transitioning failed ({target} refused '{opts.transition}'; its log says why)", file=sys.stderr)
    return 1

if __name__ == "__main__":
    sys.exit(main())

"""hydraulic-param: list/get/set/load a node's parameters through the rclpy parameter services
(what ``ros2 param`` does, for installs without the ros2 CLI; same arguments).

    hydraulic-param list /hydraulic/smc_controller
    hydraulic-param get /hydraulic/smc_controller eps
    hydraulic-param set /hydraulic/smc_controller eps 2
    hydraulic-param load /hydraulic/smc_controller config/smc_controller.yaml [--atomic]

NODE is the full node name (``/hydraulic/smc_controller``); a bare name
(``smc_controller``) is looked up in the graph and taken if exactly one node has
it. VALUE is parsed as YAML like ``ros2 param set`` (``0.5`` double, ``10``
integer, ``true`` bool, else string; the nodes take an integer for a double).
``load`` reads the file's ``/**`` section and the node's own section (the
rclpy function ``ros2 param load`` uses) and sets every parameter, printing one
line per parameter as ``ros2 param load`` does; ``--atomic`` sends them as one
request, refused as a whole if any value or their combination is invalid.

Exit codes: 0 done; 1 refused (the node's reason on stderr); 2 bad input, an
unknown node or parameter, or no answer. The functions :func:`set_parameters`,
:func:`get_parameters`, :func:`list_parameters`, :func:`load_parameter_file`
work on any rclpy node (tests and the graph demo use them).
"""
from __future__ import annotations

import sys
import time

from .common import CliError, OneLineParser

ERR = 2


def _wait(node, future, timeout: float, executor=None):
    import rclpy

    end = time.monotonic() + timeout
    while not future.done() and time.monotonic() < end:
        if executor is not None:
            executor.spin_once(timeout_sec=0.01)
        else:
            rclpy.spin_once(node, timeout_sec=0.01)
    if not future.done():
        raise TimeoutError("no answer from the parameter service")
    return future.result()


def _client(node, target: str, srv_type, name: str, timeout: float, executor=None):
    target = target if target.startswith("/") else "/" + target
    cli = node.create_client(srv_type, f"{target}/{name}")
    end = time.monotonic() + timeout
    while not cli.service_is_ready():
        if time.monotonic() > end:
            node.destroy_client(cli)
            raise TimeoutError(f"node {target} not found (no {target}/{name} service within {timeout:g} s)")
        if executor is not None:
            executor.spin_once(timeout_sec=0.02)
        else:
            time.sleep(0.02)
    return cli


def resolve_node_name(node, name: str, timeout: float = 2.0) -> str:
    """``name`` if it is a full name; for a bare name the one node in the graph that has it.

    Parameters
    ----------
    node : rclpy.node.Node
        Local node looking.
    name : str
        Full or bare node name.
    timeout : float, optional
        Discovery time [s].

    Returns
    -------
    str
        The full name.

    Raises
    ------
    CliError
        If several nodes have the bare name.
    """
    if name.startswith("/"):
        return name.rstrip("/") or name
    end = time.monotonic() + timeout
    while True:
        found = sorted(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces() if n == name)
        if len(found) == 1:
            return found[0]
        if len(found) > 1:
            raise CliError(f"{len(found)} nodes are called {name}: {', '.join(found)}; give the full name")
        if time.monotonic() > end:
            return "/" + name
        time.sleep(0.05)


def to_parameter_value(value):
    """``rcl_interfaces/ParameterValue`` of a Python value.

    Parameters
    ----------
    value : bool, int, float or str
        The value (SI units for physical parameters).

    Returns
    -------
    rcl_interfaces.msg.ParameterValue
        The message, typed after ``value``.

    Raises
    ------
    TypeError
        For any other type.
    """
    from rcl_interfaces.msg import ParameterType, ParameterValue

    v = ParameterValue()
    if isinstance(value, bool):
        v.type, v.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, str):
        v.type, v.string_value = ParameterType.PARAMETER_STRING, value
    else:
        raise TypeError(f"unsupported parameter value {value!r}")
    return v


def from_parameter_value(v):
    """Python value of an ``rcl_interfaces/ParameterValue`` (a list for arrays, None when not set)."""
    from rcl_interfaces.msg import ParameterType as T

    return {T.PARAMETER_BOOL: lambda: v.bool_value, T.PARAMETER_INTEGER: lambda: v.integer_value,
            T.PARAMETER_DOUBLE: lambda: v.double_value, T.PARAMETER_STRING: lambda: v.string_value,
            T.PARAMETER_NOT_SET: lambda: None}.get(v.type, lambda: list(v.double_array_value) or list(v.integer_array_value)
                                                   or list(v.string_array_value) or list(v.bool_array_value))()


def call_service(node, target, srv_type, srv_name, request, timeout, executor):
    """Call a node's parameter service and wait for the answer.

    Parameters
    ----------
    node : rclpy.node.Node
        Local node making the call.
    target : str
        Full name of the node called.
    srv_type : type
        Service type, e.g. ``rcl_interfaces.srv.GetParameters``.
    srv_name : str
        Service name relative to ``target``.
    request : object
        The request.
    timeout : float
        Longest wait for the service and for the answer [s].
    executor : rclpy.executors.Executor or None
        Executor to spin while waiting (None: the node alone).

    Returns
    -------
    object
        The response.

    Raises
    ------
    TimeoutError
        If the service does not appear or does not answer within ``timeout``.
    """
    cli = _client(node, target, srv_type, srv_name, timeout, executor)
    try:
        return _wait(node, cli.call_async(request), timeout, executor)
    finally:
        node.destroy_client(cli)


def get_parameters(node, target: str, names, timeout: float = 5.0, executor=None) -> dict:
    """Values of parameters of a running node.

    Parameters
    ----------
    node : rclpy.node.Node
        Local node making the call.
    target : str
        Full name of the node asked.
    names : sequence of str
        Parameter names.
    timeout : float, optional
        Longest wait [s].
    executor : rclpy.executors.Executor, optional
        Executor to spin while waiting.

    Returns
    -------
    dict
        Name -> value (SI units, as the node's parameter table; None: not set).

    Raises
    ------
    TimeoutError
        If the node does not answer within ``timeout``.
    """
    from rcl_interfaces.srv import GetParameters

    res = call_service(node, target, GetParameters, "get_parameters", GetParameters.Request(names=list(names)), timeout, executor)
    return {n: from_parameter_value(v) for n, v in zip(names, res.values)}


def list_parameters(node, target: str, timeout: float = 5.0, executor=None) -> list[str]:
    """Sorted parameter names of a running node (``target``; waits up to ``timeout`` [s], then TimeoutError)."""
    from rcl_interfaces.srv import ListParameters

    res = call_service(node, target, ListParameters, "list_parameters", ListParameters.Request(), timeout, executor)
    return sorted(res.result.names)


def set_parameters(node, target: str, values: dict, timeout: float = 5.0, executor=None,
                   atomic: bool = False) -> list[tuple[bool, str]]:
    """Set ``values`` (name -> python value, or name -> rcl_interfaces ParameterValue) on ``target``;
    [(successful, reason)] per parameter (``atomic``: one result for all, repeated).

    Parameters
    ----------
    node : rclpy.node.Node
        Local node making the call.
    target : str
        Full name of the node.
    values : dict
        Name -> value (SI units).
    timeout : float, optional
        Longest wait [s].
    executor : rclpy.executors.Executor, optional
        Executor to spin while waiting.
    atomic : bool, optional
        One all-or-nothing request.

    Returns
    -------
    list of tuple
        (successful, reason).
    """
    from rcl_interfaces.msg import Parameter, ParameterValue
    from rcl_interfaces.srv import SetParameters, SetParametersAtomically

    msgs = [Parameter(name=k, value=v if isinstance(v, ParameterValue) else to_parameter_value(v)) for k, v in values.items()]
    if atomic:
        res = call_service(node, target, SetParametersAtomically, "set_parameters_atomically",
                    SetParametersAtomically.Request(parameters=msgs), timeout, executor)
        return [(res.result.successful, res.result.reason)] * len(msgs)
    res = call_service(node, target, SetParameters, "set_parameters", SetParameters.Request(parameters=msgs), timeout, executor)
    return [(r.successful, r.reason) for r in res.results]


def file_parameters(path: str, target: str) -> dict:
    """name -> ParameterValue of a ROS parameter file for node ``target`` (its ``/**`` section and its
    own), read by the same rclpy function ``ros2 param load`` uses.

    Parameters
    ----------
    path : str
        ROS parameter file.
    target : str
        Full node name.

    Returns
    -------
    dict
        Name -> ``rcl_interfaces/ParameterValue``.
    """
    from rclpy.parameter import parameter_dict_from_yaml_file

    try:
        d = parameter_dict_from_yaml_file(path, use_wildcard=True, target_nodes=[target])
    except FileNotFoundError:
        raise CliError(f"parameter file {path} does not exist") from None
    except (RuntimeError, AttributeError, TypeError) as exc:
        raise CliError(f"parameter file {path}: {exc} (for node {target})") from None
    except Exception as exc:  # noqa: BLE001 - yaml errors
        raise CliError(f"parameter file {path} does not parse: {str(exc).splitlines()[0]}") from None
    return {name: p.value for name, p in d.items()}


def load_parameter_file(node, target: str, path: str, timeout: float = 5.0, executor=None,
                        atomic: bool = False) -> list[tuple[str, bool, str]]:
    """Set every parameter of ``path`` for ``target`` (:func:`file_parameters`); [(name, ok, reason)].

    Parameters
    ----------
    node : rclpy.node.Node
        Local node making the call.
    target : str
        Full name of the node.
    path : str
        ROS parameter file.
    timeout : float, optional
        Longest wait [s].
    executor : rclpy.executors.Executor, optional
        Executor to spin while waiting.
    atomic : bool, optional
        One all-or-nothing request.

    Returns
    -------
    list of tuple
        (name, ok, reason).
    """
    values = file_parameters(path, target)
    results = set_parameters(node, target, values, timeout, executor, atomic=atomic)
    return [(n, ok, why) for n, (ok, why) in zip(values, results)]


def parse_value(text: str):
    """A command-line parameter value: YAML bool, int, float or string (anything else: the text itself)."""
    import yaml

    try:
        v = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return v if isinstance(v, (bool, int, float, str)) else text


def main(args=None) -> int:
    """Entry point of ``hydraulic-param``: list, get, set and load parameters of a running node."""
    ap = OneLineParser(prog="hydraulic-param", description="list/get/set/load ROS parameters of a running node")
    ap.add_argument("--timeout", type=float, default=5.0)
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("set")
    s.add_argument("node"), s.add_argument("name"), s.add_argument("value")
    g = sub.add_parser("get")
    g.add_argument("node"), g.add_argument("name")
    l_ = sub.add_parser("list")
    l_.add_argument("node")
    ld = sub.add_parser("load")
    ld.add_argument("node"), ld.add_argument("parameter_file")
    ld.add_argument("--atomic", action="store_true", help="one request: all parameters or none")
    for p in (s, g, l_, ld):
        p.error = ap.error  # type: ignore[method-assign]
    try:
        opts = ap.parse_args(args)
    except SystemExit as exc:
        return int(exc.code or 0)
    return with_client_node("hydraulic-param", lambda node: _main(node, opts))


def with_client_node(prog: str, body) -> int:
    """Run ``body(node)`` with a short-lived rclpy node (namespace /hydraulic) as a command's exit code:
    no answer or bad input (TimeoutError, CliError) -> one line ``PROG: error: ...``, exit 2; Ctrl-C 130.
    (hydraulic-param and hydraulic-lifecycle.)

    Parameters
    ----------
    prog : str
        The command's name.
    body : callable
        ``body(node) -> int``.

    Returns
    -------
    int
        The exit code.
    """
    import rclpy

    from ..topics import DEFAULT_NAMESPACE

    rclpy.init()
    name = f"{prog.replace('-', '_')}_{int(time.time() * 1000) % 100000}"
    node = rclpy.create_node(name, namespace=DEFAULT_NAMESPACE)
    try:
        return body(node)
    except (TimeoutError, CliError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return ERR
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _main(node, opts) -> int:
    target = resolve_node_name(node, opts.node, opts.timeout)
    if opts.cmd == "list":
        for n in list_parameters(node, target, opts.timeout):
            print(n)
        return 0
    if opts.cmd == "get":
        if opts.name not in list_parameters(node, target, opts.timeout):
            print(f"hydraulic-param: error: node {target} has no parameter {opts.name}", file=sys.stderr)
            return ERR
        print(get_parameters(node, target, [opts.name], opts.timeout)[opts.name])
        return 0
    if opts.cmd == "load":
        results = load_parameter_file(node, target, opts.parameter_file, opts.timeout, atomic=opts.atomic)
        for name, ok, why in results:
            line = f"Set parameter {name} {'successful' if ok else 'failed'}" + (f": {why}" if why else "")
            print(line, file=sys.stdout if ok else sys.stderr)
        return 0 if all(ok for _, ok, _ in results) else 1
    ok, reason = set_parameters(node, target, {opts.name: parse_value(opts.value)}, opts.timeout)[0]
    if ok:
        print(f"Set parameter successful: {opts.name} = {opts.value}")
        return 0
    print(f"hydraulic-param: refused: {reason or 'no reason given'}", file=sys.stderr)
    return 1

if __name__ == "__main__":
    sys.exit(main())

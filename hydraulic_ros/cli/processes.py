"""Starting, watching and stopping node processes (``hydraulic-launch``, the graph demo, the
benchmarks and the test suite share this).

    p = start_module("hydraulic_ros.nodes.plant_sim", params={"clock_mode": "lockstep"},
                     params_files=["config/hydraulic_ros.yaml"], namespace="/cyl2", log_dir="/tmp/x")
    ...
    stop_all([p])            # SIGINT, SIGKILL after 5 s; name -> exit code

Every child runs in its own session (a Ctrl-C in the terminal reaches only the
parent, which stops the children in order) with ``PYTHONUNBUFFERED`` and
localhost discovery (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless set).
``die_with_parent``: the child gets SIGTERM when the parent dies, even by
SIGKILL (Linux ``PR_SET_PDEATHSIG``), so no node is orphaned.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from typing import Iterable

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def node_env(extra: dict | None = None) -> dict:
    """This process's environment for a child node: localhost discovery, the numba cache of the
    source tree, unbuffered output, the package on PYTHONPATH, plus ``extra``.

    Parameters
    ----------
    extra : dict, optional
        Further variables.

    Returns
    -------
    dict
        The environment.
    """
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))
    env["PYTHONUNBUFFERED"] = "1"
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    env.update({k: str(v) for k, v in (extra or {}).items()})
    return env


def ros_value(v) -> str:
    """A parameter value as ``-p name:=VALUE`` wants it (``true``/``false``, floats with a point).

    Parameters
    ----------
    v : bool, int, float or str
        The value (SI units for physical parameters).

    Returns
    -------
    str
        Its text.
    """
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


def ros_args(params: dict | None = None, params_files: Iterable[str] = (), namespace: str | None = None,
             extra: Iterable[str] = ()) -> list[str]:
    """``--ros-args ...`` for a node: ``-r __ns:=NS``, ``--params-file F`` (in order), ``-p k:=v``.

    Parameters
    ----------
    params : dict, optional
        Name -> value.
    params_files : iterable of str, optional
        Parameter files.
    namespace : str, optional
        Node namespace.
    extra : iterable of str, optional
        Further ROS arguments.

    Returns
    -------
    list of str
        The arguments.
    """
    out = list(extra)
    if namespace:
        out += ["-r", f"__ns:={'/' + namespace.strip('/')}"]
    for f in params_files:
        out += ["--params-file", f]
    for k, v in (params or {}).items():
        out += ["-p", f"{k}:={ros_value(v)}"]
    return ["--ros-args", *out] if out else []


def die_with_parent() -> None:
    """``preexec_fn``: SIGTERM to the child when its parent dies (Linux; elsewhere a no-op)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


class ChildProcess:
    """A command in its own process and session, stdout and stderr to ``log_path`` (None: this
    terminal), run in ``cwd`` (default: the repository root)."""

    def __init__(self, cmd: list[str], env: dict, log_path: str | None, name: str, die_with_parent_: bool = False,
                 cwd: str | None = None):
        self.cmd, self.name, self.log_path = cmd, name, log_path
        self._log = open(log_path, "wb") if log_path else None
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._log, stderr=subprocess.STDOUT if self._log else None,
                                     start_new_session=True, cwd=cwd or ROOT,
                                     preexec_fn=die_with_parent if die_with_parent_ else None)

    @property
    def pid(self) -> int:
        """Process id."""
        return self.proc.pid

    @property
    def returncode(self) -> int | None:
        """Exit code, or None while running."""
        return self.proc.poll()

    def output(self) -> str:
        """Everything the process printed so far (stdout and stderr)."""
        if self.log_path is None:
            return ""
        if self._log is not None and not self._log.closed:
            self._log.flush()
        with open(self.log_path, "rb") as fh:
            return fh.read().decode("utf-8", "replace")

    def wait_for_output(self, text: str, timeout: float = 15.0) -> bool:
        """True once ``text`` appears in the output; False on timeout or if the process died."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            if self.proc.poll() is not None:
                return text in self.output()
            time.sleep(0.05)
        return False

    def wait(self, timeout: float) -> int | None:
        """Wait up to ``timeout`` [s] for the process; its exit code, or None if it still runs."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, sig=signal.SIGINT, timeout: float = 5.0) -> int | None:
        """Stop the process and close its log file.

        Parameters
        ----------
        sig : signal.Signals, optional
            Signal sent first (default SIGINT).
        timeout : float, optional
            Wait [s] before it is killed.

        Returns
        -------
        int or None
            Its exit code.
        """
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(sig)
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5.0)
            except ProcessLookupError:
                pass
        if self._log is not None and not self._log.closed:
            self._log.close()
        return self.proc.returncode


def module_command(module: str, args: Iterable[str] = ()) -> list[str]:
    """``python -c 'from MODULE import main; sys.exit(main())' ARGS`` (no ``__main__`` guard needed).

    Parameters
    ----------
    module : str
        Module name, e.g. ``hydraulic_ros.nodes.plant_sim``.
    args : iterable of str, optional
        Its arguments.

    Returns
    -------
    list of str
        The command line.
    """
    return [sys.executable, "-c", f"import sys; from {module} import main; sys.exit(main())", *args]


def start_module(module: str, args: Iterable[str] = (), *, params: dict | None = None, params_files: Iterable[str] = (),
                 namespace: str | None = None, ros_extra: Iterable[str] = (), log_dir: str | None = None,
                 log_file: str | None = None, log_to_terminal: bool = False, name: str | None = None,
                 env: dict | None = None, die_with_parent_: bool = False) -> ChildProcess:
    """Run ``module.main()`` of this package in a child process (see the module docstring); its output
    goes to ``log_file``, else ``log_dir/NAME_<pid>_<ns>.log`` (a fresh temporary folder if None),
    unless ``log_to_terminal``.

    Parameters
    ----------
    module : str
        Module name.
    args : iterable of str, optional
        Its arguments.
    params, params_files, namespace, ros_extra
        ROS arguments (:func:`ros_args`).
    log_dir, log_file : str, optional
        Where the output goes.
    log_to_terminal : bool, optional
        Leave the output on this terminal.
    name : str, optional
        Process name (default: the module's last part).
    env : dict, optional
        Further environment variables (on top of :func:`node_env`).
    die_with_parent_ : bool, optional
        Ask the kernel to end it with this process.

    Returns
    -------
    ChildProcess
        The process.
    """
    name = name or module.rsplit(".", 1)[-1]
    cmd = module_command(module, args) + ros_args(params, params_files, namespace, ros_extra)
    log = log_file
    if not log_to_terminal and log is None:
        log_dir = log_dir or tempfile.mkdtemp(prefix="hydraulic_ros_")
        log = os.path.join(str(log_dir), f"{name}_{os.getpid()}_{time.monotonic_ns()}.log")
    return ChildProcess(cmd, node_env(env), log, name, die_with_parent_)


def stop_all(procs, sig=signal.SIGINT, timeout: float = 5.0) -> dict:
    """Stop every process (``sig``, SIGKILL after ``timeout`` s); name -> exit code. Use in ``finally``.

    Parameters
    ----------
    procs : iterable of ChildProcess
        The processes.
    sig : signal.Signals, optional
        Signal sent first.
    timeout : float, optional
        Wait [s] before SIGKILL.

    Returns
    -------
    dict
        Name -> exit code.
    """
    codes = {}
    for p in procs:
        try:
            codes[p.name] = p.stop(sig, timeout=timeout)
        except Exception:  # noqa: BLE001 - reach every child
            try:
                p.proc.kill()
            except Exception:  # noqa: BLE001
                pass
    return codes


def first_exit(procs) -> tuple[str, int] | None:
    """(name, exit code) of the first process that has ended, None while all run.

    Parameters
    ----------
    procs : iterable of ChildProcess
        The processes.

    Returns
    -------
    tuple or None
        (name, exit code).
    """
    for p in procs:
        code = p.proc.poll()
        if code is not None:
            return p.name, code
    return None


class single_threaded_pool:
    """``with single_threaded_pool(n) as pool``: a spawn ``ProcessPoolExecutor`` of ``n`` workers, each
    with one numba thread (``NUMBA_NUM_THREADS=1`` while the workers start; the old value comes back
    after), so ``n`` workers on ``n`` cores do not oversubscribe them (the diagnosis' kernels are
    numba-parallel). Used by the false-alarm benchmark and the diagnosis tests."""

    def __init__(self, workers: int):
        self.workers = int(workers)

    def __enter__(self):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor
        self._old = os.environ.get("NUMBA_NUM_THREADS")
        os.environ["NUMBA_NUM_THREADS"] = "1"
        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"))
        return self._pool.__enter__()

    def __exit__(self, *exc):
        try:
            return self._pool.__exit__(*exc)
        finally:
            if self._old is None:
                os.environ.pop("NUMBA_NUM_THREADS", None)
            else:
                os.environ["NUMBA_NUM_THREADS"] = self._old

"""Shared CLI plumbing: one-line errors, exit codes, JSON output."""
from __future__ import annotations

import argparse
import logging
import math
import sys

from ..arguments import OneLineParser  # noqa: F401 - re-exported
from ..exceptions import CliError  # noqa: F401 - re-exported
from ..jsonio import dumps, to_jsonable  # noqa: F401 - re-exported


def positive_float(name: str):
    """An argparse ``type`` that accepts a finite number > 0.

    Parameters
    ----------
    name : str
        Option name for the error message, e.g. ``"--duration"``.

    Returns
    -------
    callable
        ``conv(text) -> float``; raises ``argparse.ArgumentTypeError`` (one line) for anything else.
    """
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"{name} must be > 0, got {text}")
        return v
    return conv


def print_json(obj) -> None:
    """Print ``obj`` as JSON on stdout (the package's JSON style: :func:`~hydraulic_ros.jsonio.dumps`)."""
    print(dumps(obj))


class _PrefixedWarnings(logging.Handler):
    """Prints the package's warnings (``hydraulic_ros.*`` loggers) as ``PROG: warning: MESSAGE``."""

    def __init__(self, prog: str):
        super().__init__(logging.WARNING)
        self.prog = prog

    def emit(self, record):
        """Print the record as ``PROG: warning: ...`` on stderr (never raises)."""
        try:
            print(f"{self.prog}: warning: {record.getMessage()}", file=sys.stderr, flush=True)
        except Exception:  # noqa: BLE001 - a warning must never end the command
            self.handleError(record)


def show_warnings(prog: str) -> None:
    """Make the package's warnings (LuGre passivity, a recording's dropped partial line, ...) visible
    on stderr as one line each, ``PROG: warning: ...``. Idempotent; every command calls it first.

    Parameters
    ----------
    prog : str
        The command's name.
    """
    root = logging.getLogger("hydraulic_ros")
    for h in list(root.handlers):
        if isinstance(h, _PrefixedWarnings):
            root.removeHandler(h)
    root.addHandler(_PrefixedWarnings(prog))
    root.propagate = False


def run_cli(func, argv=None, prog: str | None = None) -> int:
    """Run ``func(argv)`` as every command of the package does (the one error style):

    - a run that could not be computed or a node graph that failed (:class:`IntegrationError`,
      :class:`GraphError`): ``PROG: error: MESSAGE``, exit 1;
    - any other of the package's errors (bad input: :class:`CliError`, :class:`ParameterError`,
      :class:`RecordingError`, :class:`IdentificationError`, ...): ``PROG: error: MESSAGE``, exit 2;
    - a file that cannot be read or written (:class:`OSError`): one line naming it, exit 1;
    - Ctrl-C: ``PROG: interrupted``, exit 130.

    The message is always one line. ``prog``: the command's name in those lines (default: the
    program's file name). Usage errors of the argument parser (:class:`OneLineParser`) are one line,
    exit 2, too.

    Parameters
    ----------
    func : callable
        The command, ``func(argv) -> int``.
    argv : list of str, optional
        Its arguments (None: ``sys.argv[1:]``).
    prog : str, optional
        The command's name.

    Returns
    -------
    int
        The exit code.
    """
    from ..exceptions import GraphError, HydraulicRosError, IntegrationError

    prog = prog or (sys.argv[0].rsplit("/", 1)[-1] if sys.argv and sys.argv[0] else "hydraulic")
    show_warnings(prog)
    try:
        return int(func(argv) or 0)
    except SystemExit as exc:  # the parser's usage error (one line printed) or --help
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    except (IntegrationError, GraphError) as exc:  # the run could not be computed / the graph failed: no result
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except HydraulicRosError as exc:
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"{prog}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


def _one_line(exc) -> str:
    return " ".join(str(exc).split())

"""The one argument parser of every command, tools and nodes alike (no rclpy, no numpy here).

:class:`OneLineParser` lives below both ``nodes``/``drivers`` and ``cli`` so that an executable in
any layer parses its arguments the same way; ``hydraulic_ros.cli.common`` re-exports it.
"""
from __future__ import annotations

import argparse


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage error is one line.

    A bad argument prints ``PROG: error: MESSAGE`` (the first line of argparse's message) on
    stderr and exits with code 2, never a usage block or a traceback.
    """

    def error(self, message):  # noqa: D401 - argparse API
        """Print ``PROG: error: MESSAGE`` (one line) and exit 2."""
        first = message.splitlines()[0] if message else "bad arguments"
        self.exit(2, f"{self.prog}: error: {first}\n")

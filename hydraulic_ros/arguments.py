"""The one argument parser of every command, tool or node (lowest layer: nodes and drivers use it
too, never :mod:`hydraulic_ros.cli`)."""
from __future__ import annotations

import argparse


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage error is one line ``PROG: error: MESSAGE`` on
    stderr, exit code 2."""

    def error(self, message):  # noqa: D401 - argparse API
        """Exit with status 2 and the first line of ``message`` only (no usage block)."""
        first = message.splitlines()[0] if message else "bad arguments"
        self.exit(2, f"{self.prog}: error: {first}\n")

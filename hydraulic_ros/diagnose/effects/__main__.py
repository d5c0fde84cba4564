"""``python -m hydraulic_ros.diagnose.effects --write-config config/effects``: render every registered
effect's ``config/effects/NAME.yaml`` from its module (:func:`render_config`); ``--check`` exits 1
naming the first file that differs from its module (the suite runs the same check)."""
from __future__ import annotations

import os
import sys

from ...arguments import OneLineParser
from . import REGISTERED, load, render_config


def main(argv=None) -> int:
    """``python -m hydraulic_ros.diagnose.effects``: render ``config/effects/NAME.yaml``; exit status 0, 2 on bad arguments."""
    ap = OneLineParser(prog="python -m hydraulic_ros.diagnose.effects",
                       description="render config/effects/NAME.yaml from the effect modules")
    ap.add_argument("--write-config", metavar="DIR", required=True, help="folder of the effect files (config/effects)")
    ap.add_argument("--check", action="store_true", help="compare instead of writing; exit 1 on a difference")
    args = ap.parse_args(argv)
    if not os.path.isdir(args.write_config):
        print(f"{ap.prog}: error: {args.write_config} is not a folder", file=sys.stderr)
        return 2
    for eff in load(REGISTERED):
        path = os.path.join(args.write_config, f"{eff.name}.yaml")
        text = render_config(eff)
        if args.check:
            old = open(path, encoding="utf-8").read() if os.path.exists(path) else None
            if old != text:
                print(f"{ap.prog}: {path} differs from {eff.name}.py (run with --write-config)", file=sys.stderr)
                return 1
        else:
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

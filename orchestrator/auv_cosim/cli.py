"""Command line: ``auv-cosim build | run | validate | compare``."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__

EPILOG = """\
examples:
  auv-cosim build                      build every FMU into ./fmus
  auv-cosim build --only AUVPlant -d out
"""


def _cmd_build(args: argparse.Namespace) -> int:
    from .build import FMUS, BuildError, build_fmu

    models = args.only or list(FMUS)
    for model in models:
        try:
            path = build_fmu(model, args.dest)
        except BuildError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        print(f"built {path}")
    return 0


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="auv-cosim",
        description="FMI co-simulation of an AUV under fuzzy sliding-mode region-tracking control.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"auv-cosim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    from .build import FMUS

    b = sub.add_parser("build", help="build the FMUs (and the SSP system) with pythonfmu",
                       description="Build the FMUs reproducibly and check each with fmpy validate.")
    b.add_argument("-d", "--dest", type=Path, default=Path("fmus"), help="output folder (default: ./fmus)")
    b.add_argument("--only", nargs="+", choices=sorted(FMUS), metavar="FMU",
                   help=f"build only these FMUs ({', '.join(sorted(FMUS))})")
    b.set_defaults(func=_cmd_build)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

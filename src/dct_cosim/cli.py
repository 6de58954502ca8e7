"""Command line interface: a thin layer over the package's functions."""

from __future__ import annotations

import argparse
import sys

from dct_cosim.build import DEFAULT_MODEL, BuildError, build_fmu


def _build(args: argparse.Namespace) -> int:
    path = build_fmu(args.model, force=args.force)
    print(path)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="dct-cosim", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    build = commands.add_parser("build", help="compile the Modelica model into an FMI 2.0 Co-Simulation FMU")
    build.add_argument("model", nargs="?", default=DEFAULT_MODEL, help="Modelica class (default: %(default)s)")
    build.add_argument("--force", action="store_true", help="rebuild even when nothing changed")
    build.set_defaults(handler=_build)
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except BuildError as error:
        print(f"dct-cosim: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""The ``ihmkit`` command line: ``demo``, ``plan``, ``experiment ...`` and ``hw ...``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

__all__ = ["main", "build_parser"]

# Each subcommand module registers itself with ``register(subparsers)``.
_REGISTRARS: list[str] = [
    "ihmkit._cli_demo",
    "ihmkit._cli_plan",
    "ihmkit._cli_experiment",
    "ihmkit.hw._cli",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ihmkit",
        description="Within-hand manipulation for simple robot hands (simulated or real).",
    )
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for modname in _REGISTRARS:
        module = __import__(modname, fromlist=["register"])
        module.register(sub)
    return parser


def _version() -> str:
    from ihmkit import __version__

    return f"ihmkit {__version__}"


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    handler: Callable[[argparse.Namespace], int] | None = getattr(args, "handler", None)
    if handler is None:
        parser.print_help()
        return 2
    from ihmkit.errors import IhmkitError

    try:
        return int(handler(args) or 0)
    except IhmkitError as err:
        print(f"ihmkit {args.command}: error: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""The ``ihmkit`` command line: ``demo``, ``plan``, ``experiment ...`` and ``hw ...``.

Also run as ``python -m ihmkit``. ``ihmkit plan --json`` reports usage errors as one
JSON object on stdout (exit code 2) instead of argparse's text on stderr.
"""

from __future__ import annotations

import argparse
import re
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

# Commands whose --json turns usage errors into a JSON object on stdout.
_JSON_COMMANDS = ("plan",)
# A comma list that starts with a negative number, e.g. "-0.1,0.1,90".
_NEGATIVE_LIST = re.compile(r"^-\.?\d[^,]*(,[^,]*)+$")


class _UsageError(Exception):
    def __init__(self, parser: argparse.ArgumentParser, message: str):
        super().__init__(message)
        self.parser = parser


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that, while ``json_errors`` is set, raises instead of exiting."""

    json_errors = False

    def error(self, message):
        if _Parser.json_errors:
            raise _UsageError(self, message)
        super().error(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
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


def _join_negative_lists(argv: list[str]) -> list[str]:
    """``--goal -0.1,0.1,90`` -> ``--goal=-0.1,0.1,90`` (argparse takes the value for an
    option otherwise) for the options that take comma lists."""
    from ihmkit._cli_plan import COMMA_LIST_OPTIONS

    out: list[str] = []
    i = 0
    while i < len(argv):
        token = argv[i]
        if token in COMMA_LIST_OPTIONS and i + 1 < len(argv) and _NEGATIVE_LIST.match(argv[i + 1]):
            out.append(f"{token}={argv[i + 1]}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out


def _usage_error_as_json(err: _UsageError) -> int:
    import json

    from ihmkit._cli_report import EXIT_INPUT, error_record

    message = f"{err.parser.prog}: {err}"
    print(json.dumps(error_record("UsageError", message, EXIT_INPUT)))
    return EXIT_INPUT


def main(argv: Sequence[str] | None = None) -> int:
    argv = _join_negative_lists(list(sys.argv[1:] if argv is None else argv))
    parser = build_parser()
    json_errors = bool(argv) and argv[0] in _JSON_COMMANDS and "--json" in argv
    _Parser.json_errors = json_errors
    try:
        args = parser.parse_args(argv)
    except _UsageError as err:
        return _usage_error_as_json(err)
    finally:
        _Parser.json_errors = False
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

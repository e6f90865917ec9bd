"""``ihmkit experiment NAME``: the papers' studies in simulation.

Each study registers itself from its own module (``register(subparsers)``), listed in
:data:`_STUDIES`; the module imports its experiment code only when it runs.
"""

from __future__ import annotations

import argparse

__all__ = ["register"]

# One module per study: ``ihmkit._cli_exp_vf`` (VF hand), ``_cli_exp_t42``, ``_cli_exp_smc``.
_STUDIES: list[str] = ["ihmkit._cli_exp_vf", "ihmkit._cli_exp_t42", "ihmkit._cli_exp_smc"]


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "experiment",
        help="reproduce a paper's study in simulation",
        description="Reproduce a paper's study in simulation (sweeps over objects, goals, "
        "methods and seeds; any concurrent.futures executor).",
    )
    studies = parser.add_subparsers(dest="study", metavar="STUDY")
    for modname in _STUDIES:
        module = __import__(modname, fromlist=["register"])
        module.register(studies)
    parser.set_defaults(handler=lambda args: _no_study(parser))


def _no_study(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2

"""The ``flexarm`` command's argument parser, assembled from one module per subcommand.

Each subcommand's module (:mod:`flexarm.cli.make_flexible`, :mod:`~flexarm.cli.info`,
:mod:`~flexarm.cli.reproduce`, :mod:`~flexarm.cli.modes`, :mod:`~flexarm.cli.validate`,
:mod:`~flexarm.cli.run`, :mod:`~flexarm.cli.view`, :mod:`~flexarm.cli.sweep`,
:mod:`~flexarm.cli.identify`) holds its
``NAME``, its options (``add_parser``, with defaults and units) and its handler
(``handle(args) -> exit status``); this module lists them in ``--help`` order.
"""

from __future__ import annotations

import argparse

from flexarm.cli import (
    identify,
    info,
    make_flexible,
    modes,
    reproduce,
    run,
    sweep,
    validate,
    view,
)

__all__ = ["DESCRIPTION", "SUBCOMMANDS", "build_parser"]

#: ``flexarm --help``'s description.
DESCRIPTION = (
    "flexarm: flexible arms from rigid URDFs, two of them holding an object, their "
    "closed-chain dynamics and hybrid position/force control. 'flexarm COMMAND --help' "
    "lists a command's options, each with its default and unit."
)

#: The subcommands' modules, in ``--help`` order.
SUBCOMMANDS = (make_flexible, info, reproduce, modes, validate, run, view, sweep, identify)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flexarm`` command; each subcommand's ``func`` is its handler."""
    parser = argparse.ArgumentParser(prog="flexarm", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True)
    for command in SUBCOMMANDS:
        command.add_parser(sub).set_defaults(func=command.handle)
    return parser

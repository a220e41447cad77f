"""The ``robonet`` command: one entry point, one subcommand per job.

Each domain package contributes its subcommands through a ``register(subparsers)``
function listed in ``_COMMAND_MODULES``; a package whose optional dependencies are not
installed simply contributes nothing.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from robonet import __version__
from robonet.errors import RoboNetError

# Modules that define ``register(subparsers)``; each adds its subcommands.
_COMMAND_MODULES = [
    "robonet.format.commands",
    "robonet.catalog.commands",
    "robonet.data.commands",
    "robonet.train.commands",
    "robonet.models.commands",
    "robonet.sim.commands",
    "robonet.demo",
    "robonet.hub.commands",
    "robonet.control.commands",
    "robonet.control.object_commands",
    "robonet.interop.commands",
    "robonet.experiments.commands",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="robonet", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"robonet {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ImportError as exc:  # optional extra not installed
            if exc.name and exc.name.startswith("robonet"):
                raise
            continue
        module.register(sub)
    _show_defaults(parser)
    return parser


def _show_defaults(parser: argparse.ArgumentParser) -> None:
    """Every option's help ends with its default, unless it has none to show."""
    for action in parser._actions:  # noqa: SLF001 - argparse keeps its options only here
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            for child in action.choices.values():
                _show_defaults(child)
        elif (action.option_strings and action.help is not argparse.SUPPRESS
              # identity, not equality: a default of 0 or 0.0 is shown, False (a plain flag) is not
              and not any(action.default is v for v in (None, False, argparse.SUPPRESS))
              and "default" not in (action.help or "")):
            action.help = f"{action.help} (default: %(default)s)" if action.help else "default: %(default)s"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # inside the try: a closed pipe shows up here, not at exit
        return code
    except RoboNetError as exc:
        print(f"robonet {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader went away (`robonet info ... | head`): stop quietly, as cat does. Later
        # writes to the closed pipe at exit would raise again, so stdout goes to devnull.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
